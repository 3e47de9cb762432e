#pragma once

// Internal: the batch loop shared by the ROS containers. A container supplies messages of the
// selected topic; the RosEventDecoder turns them into events.

#include <memory>
#include <string>
#include <vector>

#include "reader_base.hpp"
#include "ros_messages.hpp"

namespace evmocap::io::detail {

class RosReaderBase : public ReaderBase {
 public:
  std::optional<EventBatchView> next() override;

 protected:
  RosReaderBase(ByteReader bytes, const ReaderOptions& options, FileFormat format)
      : ReaderBase(std::move(bytes), options, format) {}

  /// The next message of the selected topic; false at the end of the file.
  virtual bool next_message(RosMessage& message) = 0;
  /// Name used in errors about the current message (the file, or "file message N").
  [[nodiscard]] virtual std::string message_label() const { return bytes_.name(); }

  /// Offers a topic; the first with an event type (and the requested name) is selected.
  /// @return true when this topic is (now) the selected one.
  bool offer_topic(const std::string& topic, const std::string& type_name,
                   RosSerialization serialization);
  [[nodiscard]] bool selected() const { return decoder_ != nullptr; }

 private:
  std::unique_ptr<RosEventDecoder> decoder_;
  std::vector<std::string> topics_seen_;
  bool exhausted_{false};
};

}  // namespace evmocap::io::detail
