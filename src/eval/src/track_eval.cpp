#include <algorithm>
#include <evmocap/core/assignment.hpp>
#include <evmocap/core/error.hpp>
#include <evmocap/eval/track_eval.hpp>
#include <map>
#include <set>

#include "truth_frames.hpp"

namespace evmocap::eval {
namespace {

struct Frame {
  std::vector<const TruthBox*> truths;
  std::vector<const ScoredBox*> tracks;
};

/// A body's state between frames, for switches and fragmentations.
struct BodyState {
  std::int64_t last_id{-1};  // the track it matched last, -1 before any
  bool matched_last_frame{false};
};

}  // namespace

TrackEvalResult evaluate_tracks(std::span<const ScoredBox> tracks, std::span<const TruthBox> truths,
                                const TrackEvalConfig& config) {
  if (!(config.iou > 0.0 && config.iou <= 1.0)) throw ConfigError("iou", "must lie in (0, 1]");
  if (!(config.min_visible_fraction >= 0.0 && config.min_visible_fraction <= 1.0))
    throw ConfigError("min_visible_fraction", "must lie in [0, 1]");
  TrackEvalResult result;
  std::map<std::int64_t, Frame> frames;
  for (const TruthBox& t : truths) frames[t.t_us].truths.push_back(&t);
  if (frames.empty()) {
    result.unscored = tracks.size();
    return result;
  }
  const std::int64_t max_offset_us = detail::max_time_offset_us(frames, config.max_time_offset_us);
  for (const ScoredBox& track : tracks) {
    Frame* frame = detail::nearest_frame(frames, track.t_us, max_offset_us);
    if (frame == nullptr) {
      ++result.unscored;
    } else {
      frame->tracks.push_back(&track);
    }
  }

  std::map<std::string, BodyTrackResult> bodies;
  std::map<std::string, BodyState> states;
  std::map<std::pair<std::string, std::int64_t>, std::size_t> co_matched;  // IDF1's counts
  std::map<std::int64_t, std::size_t> id_rows;                             // scored rows per id
  double iou_sum = 0.0;
  for (auto& [t_us, frame] : frames) {
    std::vector<const TruthBox*> to_find;
    std::vector<const TruthBox*> ignored;
    for (const TruthBox* t : frame.truths)
      (t->visible_fraction >= config.min_visible_fraction ? to_find : ignored).push_back(t);
    std::vector<const ScoredBox*>& scored = frame.tracks;
    if (to_find.empty() && scored.empty()) continue;
    ++result.frames;
    result.truths += to_find.size();

    std::vector<int> match_of(to_find.size(), -1);  // truth -> index into scored
    std::vector<char> track_taken(scored.size(), 0);
    // A body keeps the track it matched last while they still match.
    for (std::size_t i = 0; i < to_find.size(); ++i) {
      const std::int64_t last_id = states[to_find[i]->body].last_id;
      for (std::size_t j = 0; j < scored.size(); ++j)
        if (!track_taken[j] && scored[j]->id == last_id &&
            intersection_over_union(scored[j]->box, to_find[i]->box) >= config.iou) {
          match_of[i] = static_cast<int>(j);
          track_taken[j] = 1;
          break;
        }
    }
    std::vector<std::size_t> open_truths;
    std::vector<std::size_t> open_tracks;
    for (std::size_t i = 0; i < to_find.size(); ++i)
      if (match_of[i] < 0) open_truths.push_back(i);
    for (std::size_t j = 0; j < scored.size(); ++j)
      if (!track_taken[j]) open_tracks.push_back(j);
    AssignmentProblem problem;
    problem.rows = open_truths.size();
    problem.cols = open_tracks.size();
    problem.max_cost = 1.0 - config.iou;
    for (const std::size_t i : open_truths)
      for (const std::size_t j : open_tracks) {
        const double overlap = intersection_over_union(scored[j]->box, to_find[i]->box);
        problem.cost.push_back(overlap >= config.iou ? 1.0 - overlap : 2.0);
      }
    const std::vector<int> assigned = min_cost_assignment(problem);
    for (std::size_t row = 0; row < open_truths.size(); ++row)
      if (assigned[row] >= 0)
        match_of[open_truths[row]] =
            static_cast<int>(open_tracks[static_cast<std::size_t>(assigned[row])]);

    for (std::size_t i = 0; i < to_find.size(); ++i) {
      const TruthBox& truth = *to_find[i];
      BodyTrackResult& body = bodies[truth.body];
      BodyState& state = states[truth.body];
      body.body = truth.body;
      ++body.frames;
      body.timeline.emplace_back(
          t_us, match_of[i] < 0 ? -1 : scored[static_cast<std::size_t>(match_of[i])]->id);
      if (match_of[i] < 0) {
        ++result.misses;
        state.matched_last_frame = false;
        continue;
      }
      const ScoredBox& track = *scored[static_cast<std::size_t>(match_of[i])];
      ++result.true_positives;
      ++body.matched;
      iou_sum += intersection_over_union(track.box, truth.box);
      if (state.last_id >= 0 && state.last_id != track.id) {
        ++result.id_switches;
        ++body.id_switches;
      }
      if (state.last_id >= 0 && !state.matched_last_frame) {
        ++result.fragmentations;
        ++body.fragmentations;
      }
      if (std::find(body.ids.begin(), body.ids.end(), track.id) == body.ids.end())
        body.ids.push_back(track.id);
      state.last_id = track.id;
      state.matched_last_frame = true;
    }
    // A track no body to find took that lies on an ignored box is left out, as COCO leaves
    // crowds: the drone under another, or mostly out of the image.
    std::vector<char> kept(scored.size(), 0);
    for (std::size_t j = 0; j < scored.size(); ++j) {
      const bool taken =
          std::find(match_of.begin(), match_of.end(), static_cast<int>(j)) != match_of.end();
      const bool on_ignored = std::any_of(ignored.begin(), ignored.end(), [&](const TruthBox* t) {
        return intersection_over_union(scored[j]->box, t->box) >= config.iou;
      });
      if (!taken && on_ignored) {
        ++result.ignored;
        continue;
      }
      kept[j] = 1;
      ++result.tracked;
      ++id_rows[scored[j]->id];
      result.false_positives += !taken;
    }
    for (const TruthBox* truth : to_find)
      for (std::size_t j = 0; j < scored.size(); ++j)
        if (kept[j] && intersection_over_union(scored[j]->box, truth->box) >= config.iou)
          ++co_matched[{truth->body, scored[j]->id}];
  }

  const auto n_truths = static_cast<double>(result.truths);
  const auto tp = static_cast<double>(result.true_positives);
  result.mota =
      result.truths > 0
          ? 1.0 - static_cast<double>(result.misses + result.false_positives + result.id_switches) /
                      n_truths
          : 0.0;
  result.motp = result.true_positives > 0 ? iou_sum / tp : 0.0;
  result.precision = result.tracked > 0 ? tp / static_cast<double>(result.tracked)
                                        : (result.truths == 0 ? 1.0 : 0.0);
  result.recall = result.truths > 0 ? tp / n_truths : 1.0;

  // IDF1: each body gets at most one id (and each id one body) for the whole run, the pairing
  // that matches the most frames. Costs M - frames with M the largest count, so that leaving a
  // body alone costs M / 2 and taking a pair always pays.
  std::vector<std::string> names;
  for (const auto& [name, body] : bodies) names.push_back(name);
  std::vector<std::int64_t> ids;
  for (const auto& [id, rows] : id_rows) ids.push_back(id);
  result.track_ids = ids.size();
  std::size_t most = 1;
  for (const auto& [pair, count] : co_matched) most = std::max(most, count);
  AssignmentProblem identity;
  identity.rows = names.size();
  identity.cols = ids.size();
  identity.max_cost = static_cast<double>(most);
  for (const std::string& name : names)
    for (const std::int64_t id : ids) {
      const auto it = co_matched.find({name, id});
      identity.cost.push_back(it == co_matched.end()
                                  ? identity.max_cost + 1.0
                                  : identity.max_cost - static_cast<double>(it->second));
    }
  const std::vector<int> identity_of = min_cost_assignment(identity);
  double id_true_positives = 0.0;
  for (std::size_t r = 0; r < names.size(); ++r) {
    if (identity_of[r] < 0) continue;
    const std::int64_t id = ids[static_cast<std::size_t>(identity_of[r])];
    bodies[names[r]].identity = id;
    id_true_positives += static_cast<double>(co_matched[{names[r], id}]);
  }
  const auto rows = static_cast<double>(result.tracked);
  result.idp = rows > 0.0 ? id_true_positives / rows : 0.0;
  result.idr = n_truths > 0.0 ? id_true_positives / n_truths : 0.0;
  result.idf1 = rows + n_truths > 0.0 ? 2.0 * id_true_positives / (rows + n_truths) : 0.0;

  for (auto& [name, body] : bodies) {
    const double share = body.frames > 0
                             ? static_cast<double>(body.matched) / static_cast<double>(body.frames)
                             : 0.0;
    if (share >= 0.8) {
      ++result.mostly_tracked;
    } else if (share <= 0.2) {
      ++result.mostly_lost;
    } else {
      ++result.partly_tracked;
    }
    result.bodies.push_back(std::move(body));
  }
  return result;
}

}  // namespace evmocap::eval
