// ROS 2 bags in sqlite3 storage (.db3): tables topics(id, name, type, serialization_format) and
// messages(id, topic_id, timestamp, data), data being CDR.

#include <sqlite3.h>

#include <evmocap/core/error.hpp>
#include <string>

#include "detail/readers.hpp"
#include "detail/ros_reader_base.hpp"

namespace evmocap::io::detail {
namespace {

using Database = std::unique_ptr<sqlite3, decltype(&sqlite3_close)>;
using Statement = std::unique_ptr<sqlite3_stmt, decltype(&sqlite3_finalize)>;

class Rosbag2SqliteReader final : public RosReaderBase {
 public:
  /// Opens a file by path, or bytes in memory (read-only, without copying them).
  Rosbag2SqliteReader(ByteReader bytes, const ReaderOptions& options)
      : RosReaderBase(std::move(bytes), options, FileFormat::kRosbag2Sqlite) {
    set_geometry(std::nullopt);
    sqlite3* db = nullptr;
    const bool in_memory = bytes_.path().empty();
    const int opened = sqlite3_open_v2(in_memory ? ":memory:" : bytes_.path().c_str(), &db,
                                       SQLITE_OPEN_READONLY, nullptr);
    db_.reset(db);
    if (opened != SQLITE_OK) fail("cannot open as sqlite3");
    if (in_memory) {
      const std::span<const std::uint8_t> all = bytes_.peek_all();
      // sqlite does not write a read-only database, so casting away const is safe.
      if (sqlite3_deserialize(db_.get(), "main", const_cast<unsigned char*>(all.data()),
                              static_cast<sqlite3_int64>(all.size()),
                              static_cast<sqlite3_int64>(all.size()),
                              SQLITE_DESERIALIZE_READONLY) != SQLITE_OK) {
        fail("cannot open as sqlite3 (" + std::string(sqlite3_errmsg(db_.get())) + ")");
      }
    }
    const Statement topics_statement =
        prepare("SELECT id, name, type, serialization_format FROM topics ORDER BY id");
    sqlite3_stmt* topics = topics_statement.get();
    std::optional<std::int64_t> topic_id;
    while (step(topics)) {
      const std::string name = text(topics, 1), type = text(topics, 2), format = text(topics, 3);
      if (!topic_id && format == "cdr" && offer_topic(name, type, RosSerialization::kCdr)) {
        topic_id = sqlite3_column_int64(topics, 0);
      } else if (!topic_id && format != "cdr") {
        offer_topic(name, type + ", " + format + " serialization", RosSerialization::kCdr);
      }
    }
    if (!topic_id) return;  // next() reports the topics that were found
    const Statement count = prepare("SELECT COUNT(*) FROM messages WHERE topic_id = ?");
    sqlite3_bind_int64(count.get(), 1, *topic_id);
    if (step(count.get())) {
      total_messages_ = static_cast<std::uint64_t>(sqlite3_column_int64(count.get(), 0));
    }
    messages_ = prepare("SELECT id, data FROM messages WHERE topic_id = ? ORDER BY id");
    sqlite3_bind_int64(messages_.get(), 1, *topic_id);
  }

  [[nodiscard]] std::uint64_t bytes_consumed() const override {
    if (total_messages_ == 0) return 0;
    return bytes_.size() * messages_read_ / total_messages_;
  }

 private:
  bool next_message(RosMessage& message) override {
    if (!messages_ || !step(messages_.get())) return false;
    ++messages_read_;
    message_id_ = sqlite3_column_int64(messages_.get(), 0);
    const void* blob = sqlite3_column_blob(messages_.get(), 1);
    const int size = sqlite3_column_bytes(messages_.get(), 1);
    message.data = std::span<const std::uint8_t>(static_cast<const std::uint8_t*>(blob),
                                                 static_cast<std::size_t>(size));
    message.file_offset = std::nullopt;  // errors name the message (message_label())
    return true;
  }

  [[nodiscard]] std::string message_label() const override {
    return bytes_.name() + " (message id " + std::to_string(message_id_) + ")";
  }

  Statement prepare(const char* sql) {
    sqlite3_stmt* statement = nullptr;
    const int prepared = sqlite3_prepare_v2(db_.get(), sql, -1, &statement, nullptr);
    Statement owned(statement, &sqlite3_finalize);
    if (prepared != SQLITE_OK) {
      fail("not a ROS 2 bag (" + std::string(sqlite3_errmsg(db_.get())) + ")");
    }
    return owned;
  }

  bool step(sqlite3_stmt* statement) {
    const int result = sqlite3_step(statement);
    if (result == SQLITE_ROW) return true;
    if (result == SQLITE_DONE) return false;
    fail(std::string("sqlite3: ") + sqlite3_errmsg(db_.get()));
  }

  static std::string text(sqlite3_stmt* statement, int column) {
    const unsigned char* value = sqlite3_column_text(statement, column);
    return value == nullptr ? std::string() : std::string(reinterpret_cast<const char*>(value));
  }

  [[noreturn]] void fail(const std::string& what) const { throw FormatError(what, bytes_.name()); }

  Database db_{nullptr, &sqlite3_close};
  Statement messages_{nullptr, &sqlite3_finalize};
  std::uint64_t total_messages_{0};
  std::uint64_t messages_read_{0};
  std::int64_t message_id_{0};
};

}  // namespace

std::unique_ptr<EventReader> open_rosbag2_sqlite_reader(ByteReader bytes,
                                                        const ReaderOptions& options) {
  return std::make_unique<Rosbag2SqliteReader>(std::move(bytes), options);
}

}  // namespace evmocap::io::detail
