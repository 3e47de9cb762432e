// evmocap eval-tracks --tracks TRACKS.csv --gt BOXES.csv --out DIR: CLEAR MOT, the identity
// metrics and an identity timeline of tracks against the true boxes.

#include <evmocap/core/error.hpp>
#include <evmocap/eval/plot.hpp>
#include <evmocap/eval/track_eval.hpp>
#include <evmocap/io/boxes_csv.hpp>
#include <evmocap/io/text_file.hpp>
#include <iomanip>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "commands.hpp"
#include "output_folder.hpp"
#include "overlays.hpp"

namespace evmocap::cli {
namespace {

struct EvalTracksArguments {
  std::string tracks;
  std::string gt;
  std::string out;
  double iou{0.5};
  double min_visible{0.5};
  bool force{false};
};

void run_eval_tracks(const EvalTracksArguments& args) {
  eval::TrackEvalConfig config;
  config.iou = args.iou;
  config.min_visible_fraction = args.min_visible;
  const auto tracks = io::read_tracks_csv(args.tracks);
  const auto truths = io::read_truth_boxes_csv(args.gt);
  if (truths.empty()) throw FormatError("no true boxes", args.gt, 0);
  const eval::TrackEvalResult r = eval::evaluate_tracks(tracks, truths, config);

  StagingFolder staging(args.out, args.force);
  const std::filesystem::path dir = staging.path();
  nlohmann::ordered_json summary;
  summary["iou"] = args.iou;
  summary["min_visible_fraction"] = args.min_visible;
  summary["mota"] = r.mota;
  summary["motp"] = r.motp;
  summary["idf1"] = r.idf1;
  summary["idp"] = r.idp;
  summary["idr"] = r.idr;
  summary["id_switches"] = r.id_switches;
  summary["fragmentations"] = r.fragmentations;
  summary["precision"] = r.precision;
  summary["recall"] = r.recall;
  summary["true_positives"] = r.true_positives;
  summary["false_positives"] = r.false_positives;
  summary["misses"] = r.misses;
  summary["frames"] = r.frames;
  summary["truths"] = r.truths;
  summary["track_rows"] = r.tracked;
  summary["ignored"] = r.ignored;
  summary["unscored"] = r.unscored;
  summary["track_ids"] = r.track_ids;
  summary["mostly_tracked"] = r.mostly_tracked;
  summary["partly_tracked"] = r.partly_tracked;
  summary["mostly_lost"] = r.mostly_lost;
  nlohmann::ordered_json bodies = nlohmann::json::array();
  for (const eval::BodyTrackResult& b : r.bodies)
    bodies.push_back({{"body", b.body},
                      {"frames", b.frames},
                      {"matched", b.matched},
                      {"id_switches", b.id_switches},
                      {"fragmentations", b.fragmentations},
                      {"ids", b.ids},
                      {"identity", b.identity}});
  summary["bodies"] = bodies;
  io::write_text_file(dir / "summary.json", summary.dump(2) + "\n");

  // Identity timeline: a row per body, a bar per run of frames with one track id.
  eval::Chart chart;
  chart.title = "Track id matched to each drone over time (colour = id, gap = none)";
  chart.x_label = "time (s)";
  chart.height_px = std::max(200, 60 + 28 * static_cast<int>(r.bodies.size()));
  for (std::size_t row = 0; row < r.bodies.size(); ++row) {
    const auto& timeline = r.bodies[row].timeline;
    chart.rows.push_back(r.bodies[row].body);
    for (std::size_t i = 0; i < timeline.size();) {
      std::size_t j = i;
      while (j + 1 < timeline.size() && timeline[j + 1].second == timeline[i].second) ++j;
      if (timeline[i].second >= 0) {
        const double start_s = static_cast<double>(timeline[i].first) * 1e-6;
        const double end_s = static_cast<double>(timeline[j].first) * 1e-6;
        chart.spans.push_back({static_cast<int>(row), start_s, std::max(end_s, start_s + 0.005),
                               track_colour(timeline[i].second)});
      }
      i = j + 1;
    }
  }
  eval::write_chart(chart, dir / "identities");

  std::ostringstream table;
  table << std::fixed << std::setprecision(4) << "MOTA " << r.mota << "  IDF1 " << r.idf1
        << "  MOTP " << r.motp << "  (IoU " << std::setprecision(2) << args.iou << ")\n"
        << r.id_switches << " identity switches, " << r.fragmentations << " fragmentations, "
        << r.track_ids << " track ids for " << r.bodies.size() << " drones\n"
        << std::setprecision(4) << "precision " << r.precision << "  recall " << r.recall << "  ("
        << r.false_positives << " false, " << r.misses << " missed of " << r.truths << " boxes in "
        << r.frames << " frames)\n"
        << "mostly tracked " << r.mostly_tracked << ", partly " << r.partly_tracked
        << ", mostly lost " << r.mostly_lost;
  if (r.ignored > 0) table << "; " << r.ignored << " rows on hidden boxes, ignored";
  if (r.unscored > 0) table << "; " << r.unscored << " at times without true boxes, unscored";
  table << "\n";
  std::ostringstream html;
  html << "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>evmocap tracking "
          "evaluation</title><style>body{font-family:sans-serif;max-width:960px;margin:2em auto;"
          "color:#222}td,th{padding:2px 10px;text-align:right}</style></head><body>\n"
          "<h1>evmocap tracking evaluation</h1>\n<p>"
       << eval::xml_escaped(args.tracks) << " against " << eval::xml_escaped(args.gt)
       << "</p>\n<pre>" << eval::xml_escaped(table.str())
       << "</pre>\n<img src=\"identities.svg\" alt=\"identities over time\">\n"
          "<table><tr><th>drone</th><th>matched</th><th>switches</th><th>fragments</th>"
          "<th>ids</th></tr>\n";
  for (const eval::BodyTrackResult& b : r.bodies) {
    std::string ids;
    for (const std::int64_t id : b.ids) ids += (ids.empty() ? "" : " ") + std::to_string(id);
    html << "<tr><td>" << eval::xml_escaped(b.body) << "</td><td>" << b.matched << " / " << b.frames
         << "</td><td>" << b.id_switches << "</td><td>" << b.fragmentations << "</td><td>" << ids
         << "</td></tr>\n";
  }
  html << "</table>\n</body></html>\n";
  io::write_text_file(dir / "report.html", html.str());
  staging.commit();
  std::cout << table.str() << "-> " << args.out << "\n";
}

}  // namespace

void register_eval_tracks(CLI::App& app) {
  auto args = std::make_shared<EvalTracksArguments>();
  CLI::App* command = app.add_subcommand(
      "eval-tracks", "Score tracks against true boxes: MOTA, IDF1, identity switches, fragments");
  command
      ->add_option("--tracks", args->tracks,
                   "Tracks (CSV: t_s,id,x_min_px,y_min_px,x_max_px,y_max_px,score,...)")
      ->required();
  command
      ->add_option("--gt", args->gt,
                   "True boxes (CSV: t_s,body,x_min_px,y_min_px,x_max_px,y_max_px[,visible_"
                   "fraction], as the simulator's gt/boxes.csv)")
      ->required();
  command->add_option("--out", args->out, "Output folder (written completely or not at all)")
      ->required();
  command->add_option("--iou", args->iou,
                      "A track overlapping a true box this much finds it (default 0.5)");
  command->add_option("--min-visible", args->min_visible,
                      "True boxes seen less than this are ignored (default 0.5)");
  command->add_flag("--force", args->force, "Replace a non-empty output folder");
  command->callback([args] { run_eval_tracks(*args); });
}

}  // namespace evmocap::cli
