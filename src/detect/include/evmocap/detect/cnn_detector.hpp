#pragma once

/// @file
/// The CNN detector: a trained CentreNet-lite network (see cnn_model_file.hpp) run on each
/// window's CnnFrame. The per-event work is CnnInput's; per window, one forward pass on one core
/// and its peaks as boxes. The network runs in the library evmocap_detect_cnn (libtorch), loaded
/// the first time a model is; without it (built without libtorch) loading a model is a
/// ConfigError.

#include <evmocap/core/event.hpp>
#include <evmocap/core/image_box.hpp>
#include <evmocap/detect/cnn_input.hpp>
#include <evmocap/detect/cnn_model_file.hpp>
#include <evmocap/detect/hidden_drones.hpp>
#include <evmocap/detect/rotor_detector.hpp>
#include <filesystem>
#include <memory>
#include <span>
#include <vector>

namespace evmocap::detect {

/// A trained network and its header (shareable between detectors).
class CnnModel;

/// @brief Reads a model file.
/// @throws IoError when it cannot be read, FormatError when it is not a model, of another format
/// version, or its weights do not fit its header; ConfigError when the CNN library is not there.
[[nodiscard]] std::shared_ptr<CnnModel> load_cnn_model(const std::filesystem::path& path);
[[nodiscard]] const CnnModelHeader& model_header(const CnnModel& model);
/// @return the network's trainable parameters.
[[nodiscard]] std::int64_t model_parameters(const CnnModel& model);

struct CnnDetectorConfig {
  SensorGeometry sensor{};
  std::int64_t window_us{0};  ///< 0: the model's
  double min_score{0.3};
  int threads{1};  ///< libtorch's intra-op threads
  /// A box stands only with a rotor in it: at least this many of its input cells with
  /// `min_rotor_votes_per_20ms` repeated blade-pass periods (the rotor detector's rotor cells).
  /// A textured floor under a shaking camera, or sensor noise, gives the network outlines but
  /// no rotor. 0: every box the network scores.
  int min_rotor_cells{2};
  double min_rotor_votes_per_20ms{4.0};
  /// A box whose IoU with a higher-scoring box of the window exceeds this is dropped (a second
  /// peak of one drone); 1: none dropped. Two drones one over the other overlap up to about 0.75.
  double max_overlap_iou{0.7};
  /// A box more than this share of whose area lies inside a higher-scoring box at least
  /// kWholeOverPartArea times its size is dropped too: the network's box of a part of a large
  /// drone, beside its box of the whole (on the held-out randomised scenes, 0.8 took precision
  /// from 0.664 to 0.720 at the same recall). Not where the larger box also holds another drone's
  /// (kBlendedShare, kBlendedMinArea). 1: none dropped.
  double max_inside_share{0.8};
  /// A drone hidden under or over another (one box for both) keeps its box this long at its
  /// last speed (hidden_drones.hpp); 0: off.
  std::int64_t keep_hidden_us{1'000'000};
  /// The network sizes small drones poorly (its boxes of 20-30 px drones over a busy floor are
  /// about 1.5 times too large): a box at most this long whose rotor cells make an about square
  /// block of less than 80 % of its area becomes that block. Larger drones' rotors may show in
  /// part only (blades about as bright as the floor), and their boxes are the network's. 0: off.
  double rotor_fit_max_px{56.0};
  /// Rotors the network gave no box: rotor cells (as above) at most rotor_merge_gap_px apart are
  /// one drone, and an about square one no box of the network's touches, not cut by the image's
  /// edge, is a box of its own where it scores at least this (the rotor detector's score,
  /// 1 - exp(-votes per 20 ms / 1000)). The network misses small drones over a busy floor that
  /// their rotors still show. 1: off.
  double rotor_box_min_score{0.45};
  double rotor_merge_gap_px{RotorDetectorConfig{}.merge_gap_px};
};

/// @brief Keeps `boxes` by falling score, dropping each whose IoU with a higher-scoring box kept
/// before it exceeds `max_overlap_iou` (a second peak of one drone's heat: a large drone's
/// spreads over many cells) or that lies nested in one (kNestedShare, kNestedMinIou), and each
/// that lies more than `max_inside_share` inside a kept box
/// kWholeOverPartArea times its size, unless that box holds more than kBlendedShare of another
/// kept box (then it is two drones' blend, one flying over the other).
void drop_repeated_boxes(std::vector<Detection>& boxes, double max_overlap_iou,
                         double max_inside_share = 1.0);
/// How much larger than a box a box holding it must be for the box to count as its part.
inline constexpr double kWholeOverPartArea = 1.5;
/// A box more than kNestedShare inside a kept box, their IoU over kNestedMinIou, repeats it (a
/// second peak of one drone's heat, a little smaller; unless max_inside_share is 1). On the
/// held-out randomised scenes this took precision from 0.728 to 0.736 at the same recall.
inline constexpr double kNestedMinIou = 0.5;
inline constexpr double kNestedShare = 0.85;
/// A box holding this share of another kept box at least kBlendedMinArea its size covers two
/// drones, and no box is its part.
inline constexpr double kBlendedShare = 0.5;
inline constexpr double kBlendedMinArea = 0.35;

/// @brief The CNN detector, window by window over a time-ordered stream: the same calls as
/// RotorDetector.
class CnnDetector {
 public:
  /// @throws ConfigError("--model") for a sensor of another size than the model takes, and for
  /// settings out of range.
  CnnDetector(std::shared_ptr<CnnModel> model, CnnDetectorConfig config);
  ~CnnDetector();
  CnnDetector(const CnnDetector&) = delete;
  CnnDetector& operator=(const CnnDetector&) = delete;

  /// Adds events in time order; calls `on_window(t_end_us, std::span<const Detection>, events)`
  /// for each window they complete.
  template <class OnWindow>
  void push(EventSpan events, OnWindow&& on_window) {
    input_.push(events, [&](const CnnFrame& frame) {
      detect(frame);
      on_window(frame.t_end_us, std::span<const Detection>(detections_), frame.events);
    });
  }
  template <class OnWindow>
  void flush(OnWindow&& on_window) {
    input_.flush([&](const CnnFrame& frame) {
      detect(frame);
      on_window(frame.t_end_us, std::span<const Detection>(detections_), frame.events);
    });
  }

  [[nodiscard]] const CnnDetectorConfig& config() const { return config_; }
  [[nodiscard]] std::uint64_t off_sensor_events() const { return input_.off_sensor_events(); }
  /// One window's boxes from its frame (for tests and benchmarks).
  [[nodiscard]] std::span<const Detection> detect_frame(const CnnFrame& frame) {
    detect(frame);
    return detections_;
  }

 private:
  void detect(const CnnFrame& frame);

  std::shared_ptr<CnnModel> model_;
  CnnDetectorConfig config_;
  CnnInput input_;
  /// Appends a box for each cluster of the frame's rotor cells that no box of detections_
  /// touches and that scores rotor_box_min_score.
  void add_rotor_boxes(const CnnFrame& frame, double min_rotor_value);
  /// Fits `d` to `rotors`, its rotor cells' box, where rotor_fit_max_px says so.
  void fit_to_rotors(Detection& d, const ImageBox& rotors) const;
  std::vector<ScoredBox> boxes_;
  std::vector<Detection> detections_;
  std::vector<std::int32_t> rotor_labels_;  // per input cell, clustering scratch
  std::vector<int> rotor_stack_;
  HiddenDrones hidden_;
};

}  // namespace evmocap::detect
