#include <gtest/gtest.h>

#include <evmocap/core/error.hpp>
#include <evmocap/io/boxes_csv.hpp>

namespace evmocap::io {
namespace {

TEST(BoxesCsv, ReadsDetectionsAndTheSimulatorsBoxes) {
  const auto detections = parse_detections_csv(
      "t_s,x_min_px,y_min_px,x_max_px,y_max_px,score,votes\n"
      "0.020000,1.5,2,30,40.25,0.9,123\n\n0.04,0,0,1,1,0.1,5\n",
      "det.csv");
  ASSERT_EQ(detections.size(), 2u);
  EXPECT_EQ(detections[0].t_us, 20000);
  EXPECT_DOUBLE_EQ(detections[0].box.x_min_px, 1.5);
  EXPECT_DOUBLE_EQ(detections[0].box.y_max_px, 40.25);
  EXPECT_DOUBLE_EQ(detections[0].score, 0.9);
  EXPECT_EQ(detections[0].id, -1);
  const auto tracks = parse_detections_csv(
      "t_s,x_min_px,y_min_px,x_max_px,y_max_px,score,id\n0.02,0,0,1,1,0.5,7\n", "tracks.csv");
  EXPECT_EQ(tracks.at(0).id, 7);
  const auto truths = parse_truth_boxes_csv(
      "t_s,body,x_min_px,y_min_px,x_max_px,y_max_px,visible_fraction\n"
      "0.000000,tello1,440.84,83.68,475.33,118.15,0.681\n",
      "boxes.csv");
  ASSERT_EQ(truths.size(), 1u);
  EXPECT_EQ(truths[0].body, "tello1");
  EXPECT_DOUBLE_EQ(truths[0].visible_fraction, 0.681);
  // Without the visible_fraction column every box counts as seen.
  EXPECT_DOUBLE_EQ(
      parse_truth_boxes_csv("t_s,body,x_min_px,y_min_px,x_max_px,y_max_px\n0,a,0,0,1,1\n", "b")
          .at(0)
          .visible_fraction,
      1.0);
}

TEST(BoxesCsv, ReadsTracksAndRefusesAFractionalId) {
  const auto tracks = parse_tracks_csv(
      "t_s,id,x_min_px,y_min_px,x_max_px,y_max_px,score,state,x_m\n"
      "0.040000,3,10,20,40,50,0.95,confirmed,0.5\n",
      "tracks.csv");
  ASSERT_EQ(tracks.size(), 1u);
  EXPECT_EQ(tracks[0].t_us, 40000);
  EXPECT_EQ(tracks[0].id, 3);
  EXPECT_DOUBLE_EQ(tracks[0].box.x_max_px, 40.0);
  EXPECT_DOUBLE_EQ(tracks[0].score, 0.95);
  EXPECT_THROW((void)parse_tracks_csv("t_s,id,x_min_px,y_min_px,x_max_px,y_max_px,score\n"
                                      "0,1.5,0,0,1,1,1\n",
                                      "t.csv"),
               FormatError);
  EXPECT_THROW((void)parse_tracks_csv("t_s,x_min_px,y_min_px,x_max_px,y_max_px,score\n", "t.csv"),
               FormatError);
}

TEST(BoxesCsv, ABadHeaderOrLineNamesItsLineAndByte) {
  const auto message = [](auto parse, const std::string& text) -> std::string {
    try {
      (void)parse(text, "f.csv");
    } catch (const FormatError& e) {
      return e.what();
    }
    return "no error";
  };
  const auto detections = [](const std::string& t, const std::string& f) {
    return parse_detections_csv(t, f);
  };
  const auto truths = [](const std::string& t, const std::string& f) {
    return parse_truth_boxes_csv(t, f);
  };
  EXPECT_NE(message(detections, "t_s,x,y\n").find("the header must start with t_s,x_min_px"),
            std::string::npos);
  EXPECT_NE(message(detections, "t_s,x_min_px,y_min_px,x_max_px,y_max_px,score\n0,5,0,1,1,1\n")
                .find("line 2: the box's max edge lies before its min edge at byte 46"),
            std::string::npos);
  EXPECT_NE(message(detections, "t_s,x_min_px,y_min_px,x_max_px,y_max_px,score\n0,0,0,1,1,x\n")
                .find("score is not a number"),
            std::string::npos);
  EXPECT_NE(
      message(truths,
              "t_s,body,x_min_px,y_min_px,x_max_px,y_max_px,visible_fraction\n0,a,0,0,1,1,2\n")
          .find("visible_fraction must be a number in [0, 1]"),
      std::string::npos);
  EXPECT_NE(message(detections, "").find("empty"), std::string::npos);
}

}  // namespace
}  // namespace evmocap::io
