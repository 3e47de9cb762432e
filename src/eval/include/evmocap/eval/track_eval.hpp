#pragma once

/// @file
/// @brief Multi-object tracking metrics against true boxes: CLEAR MOT (MOTA, MOTP, identity
/// switches, fragmentations), the identity metrics (IDF1, IDP, IDR) and mostly tracked / lost.
///
/// Frames are the truth's times; each track row counts at the truth time nearest it (within
/// `max_time_offset_us`), as detection_eval does. A track box and a true box match at IoU >=
/// `iou`. Per frame, a true body keeps the track it matched last when they still match; the
/// others are matched by optimal assignment (Hungarian) on 1 - IoU. A body matched to another
/// track than the last one it was matched to is an identity switch; a body matched again after
/// frames unmatched is a fragmentation. True boxes less visible than `min_visible_fraction` are
/// ignored: a track on one is neither right nor wrong, and losing one is no miss. IDF1 assigns
/// each true body at most one track id for the whole run, maximising the frames they match in.

#include <evmocap/core/image_box.hpp>
#include <span>
#include <string>
#include <utility>
#include <vector>

namespace evmocap::eval {

struct TrackEvalConfig {
  double iou{0.5};
  double min_visible_fraction{0.5};
  /// -1: half the median spacing of the truth's times.
  std::int64_t max_time_offset_us{-1};
};

/// @brief One true body's share of the result.
struct BodyTrackResult {
  std::string body;
  std::size_t frames{0};   ///< frames it was to be found in
  std::size_t matched{0};  ///< of those, frames a track matched it
  std::size_t id_switches{0};
  std::size_t fragmentations{0};
  std::vector<std::int64_t> ids;  ///< the track ids it was matched to, in order of first match
  std::int64_t identity{-1};      ///< its track id by IDF1's assignment, -1 for none
  /// Per frame it was to be found in: the time and the track id matched, -1 for none.
  std::vector<std::pair<std::int64_t, std::int64_t>> timeline;
};

struct TrackEvalResult {
  std::size_t frames{0};    ///< truth times with a track or a body to find
  std::size_t truths{0};    ///< true boxes to find, over the frames
  std::size_t tracked{0};   ///< track rows scored (not on an ignored box)
  std::size_t unscored{0};  ///< track rows with no truth time near them
  std::size_t ignored{0};   ///< track rows on an ignored true box
  std::size_t true_positives{0};
  std::size_t false_positives{0};
  std::size_t misses{0};
  std::size_t id_switches{0};
  std::size_t fragmentations{0};
  double mota{0.0};
  double motp{0.0};  ///< mean IoU of the matches
  double precision{0.0};
  double recall{0.0};
  double idf1{0.0};
  double idp{0.0};
  double idr{0.0};
  std::size_t track_ids{0};       ///< distinct track ids scored
  std::size_t mostly_tracked{0};  ///< bodies matched in at least 80 % of their frames
  std::size_t partly_tracked{0};
  std::size_t mostly_lost{0};           ///< bodies matched in at most 20 % of their frames
  std::vector<BodyTrackResult> bodies;  ///< by name
};

/// @param tracks track rows (ScoredBox::id is the track's identity).
/// @throws ConfigError for an IoU outside (0, 1] or a visible fraction outside [0, 1].
[[nodiscard]] TrackEvalResult evaluate_tracks(std::span<const ScoredBox> tracks,
                                              std::span<const TruthBox> truths,
                                              const TrackEvalConfig& config = {});

}  // namespace evmocap::eval
