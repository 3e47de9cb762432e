#include "detail/ros_reader_base.hpp"

#include <evmocap/core/error.hpp>

namespace evmocap::io::detail {

bool RosReaderBase::offer_topic(const std::string& topic, const std::string& type_name,
                                RosSerialization serialization) {
  if (decoder_) return topic == info_.topic;
  topics_seen_.push_back(topic + " [" + type_name + "]");
  const std::optional<RosEventType> type = ros_event_type(type_name);
  if (!type) return false;
  if (!options_.topic.empty() && topic != options_.topic) return false;
  decoder_ = std::make_unique<RosEventDecoder>(*type, serialization, options_);
  info_.topic = topic;
  info_.header.emplace_back("message type", type_name);
  return true;
}

std::optional<EventBatchView> RosReaderBase::next() {
  DecodeOutput output = begin_batch();
  while (output.room() >= 32 && !exhausted_) {
    if (decoder_ && decoder_->pending()) {
      decoder_->decode(output, counters_, guard_, message_label());
      continue;
    }
    RosMessage message;
    if (!next_message(message)) {
      exhausted_ = true;
      break;
    }
    decoder_->start(message, info_, counters_, message_label());
  }
  if (exhausted_ && !decoder_) {
    std::string seen;
    for (const std::string& t : topics_seen_) seen += (seen.empty() ? "" : ", ") + t;
    throw FormatError(options_.topic.empty()
                          ? "no topic with an event message type (event_camera_msgs/EventPacket, "
                            "dvs_msgs/EventArray); topics: " +
                                (seen.empty() ? "none" : seen)
                          : "no event topic named '" + options_.topic +
                                "'; topics: " + (seen.empty() ? "none" : seen),
                      bytes_.name());
  }
  return end_batch(output, exhausted_ && !(decoder_ && decoder_->pending()));
}

}  // namespace evmocap::io::detail
