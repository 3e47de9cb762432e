// evmocap eval-detections --detections DET.csv --gt BOXES.csv --out DIR: precision, recall, F1
// and COCO average precision of boxes against the true ones.

#include <evmocap/core/error.hpp>
#include <evmocap/eval/detection_eval.hpp>
#include <evmocap/eval/plot.hpp>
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

namespace evmocap::cli {
namespace {

struct EvalDetectionsArguments {
  std::string detections;
  std::string gt;
  std::string out;
  double iou{0.5};
  double min_visible{0.5};
  bool force{false};
};

void run_eval_detections(const EvalDetectionsArguments& args) {
  eval::DetectionEvalConfig config;
  config.iou = args.iou;
  config.min_visible_fraction = args.min_visible;
  const auto detections = io::read_detections_csv(args.detections);
  const auto truths = io::read_truth_boxes_csv(args.gt);
  if (truths.empty()) throw FormatError("no true boxes", args.gt, 0);
  const eval::DetectionEvalResult r = eval::evaluate_detections(detections, truths, config);

  StagingFolder staging(args.out, args.force);
  const std::filesystem::path dir = staging.path();
  nlohmann::ordered_json summary;
  summary["iou"] = args.iou;
  summary["min_visible_fraction"] = args.min_visible;
  summary["precision"] = r.precision;
  summary["recall"] = r.recall;
  summary["f1"] = r.f1;
  summary["ap50"] = r.ap50;
  summary["ap50_95"] = r.ap50_95;
  summary["frames"] = r.frames;
  summary["truths"] = r.truths;
  summary["detections"] = r.detections;
  summary["true_positives"] = r.true_positives;
  summary["false_positives"] = r.false_positives;
  summary["false_negatives"] = r.truths - r.true_positives;
  summary["ignored"] = r.ignored;
  summary["unscored"] = r.unscored;
  io::write_text_file(dir / "summary.json", summary.dump(2) + "\n");

  eval::Chart chart;
  chart.title = "Precision against recall at IoU 0.5, by score";
  chart.x_label = "recall";
  chart.y_label = "precision";
  eval::LineSeries curve;
  curve.name = "detections";
  for (const auto& [recall, precision] : r.precision_recall_50) {
    curve.x.push_back(recall);
    curve.y.push_back(precision);
  }
  if (!curve.x.empty()) chart.lines.push_back(curve);
  eval::write_chart(chart, dir / "precision_recall");

  std::ostringstream table;
  table << std::fixed << std::setprecision(4) << "precision " << r.precision << "  recall "
        << r.recall << "  F1 " << r.f1 << "  (IoU " << std::setprecision(2) << args.iou << ")\n"
        << std::setprecision(4) << "AP50 " << r.ap50 << "  AP50-95 " << r.ap50_95 << "\n"
        << r.true_positives << " right, " << r.false_positives << " wrong, "
        << r.truths - r.true_positives << " missed of " << r.truths << " boxes in " << r.frames
        << " frames";
  if (r.ignored > 0) table << "; " << r.ignored << " on hidden boxes, ignored";
  if (r.unscored > 0) table << "; " << r.unscored << " at times without true boxes, unscored";
  table << "\n";
  std::ostringstream html;
  html << "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>evmocap detection "
          "evaluation</title><style>body{font-family:sans-serif;max-width:960px;margin:2em auto;"
          "color:#222}</style></head><body>\n<h1>evmocap detection evaluation</h1>\n<p>"
       << eval::xml_escaped(args.detections) << " against " << eval::xml_escaped(args.gt)
       << "</p>\n<pre>" << eval::xml_escaped(table.str())
       << "</pre>\n<img src=\"precision_recall.svg\" alt=\"precision against recall\">\n"
          "</body></html>\n";
  io::write_text_file(dir / "report.html", html.str());
  staging.commit();
  std::cout << table.str() << "-> " << args.out << "\n";
}

}  // namespace

void register_eval_detections(CLI::App& app) {
  auto args = std::make_shared<EvalDetectionsArguments>();
  CLI::App* command = app.add_subcommand(
      "eval-detections", "Score boxes against true ones: precision, recall, F1, AP50, AP50-95");
  command
      ->add_option("--detections", args->detections,
                   "Detections (CSV: t_s,x_min_px,y_min_px,x_max_px,y_max_px,score,...)")
      ->required();
  command
      ->add_option("--gt", args->gt,
                   "True boxes (CSV: t_s,body,x_min_px,y_min_px,x_max_px,y_max_px[,visible_"
                   "fraction], as the simulator's gt/boxes.csv)")
      ->required();
  command->add_option("--out", args->out, "Output folder (written completely or not at all)")
      ->required();
  command->add_option("--iou", args->iou,
                      "A detection overlapping a true box this much finds it (default 0.5)");
  command->add_option("--min-visible", args->min_visible,
                      "True boxes seen less than this are ignored (default 0.5)");
  command->add_flag("--force", args->force, "Replace a non-empty output folder");
  command->callback([args] { run_eval_detections(*args); });
}

}  // namespace evmocap::cli
