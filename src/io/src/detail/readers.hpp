#pragma once

// Internal: the constructors of the concrete readers, called by open_event_reader().

#include <evmocap/io/event_reader.hpp>
#include <filesystem>
#include <memory>

namespace evmocap::io::detail {

std::unique_ptr<EventReader> open_raw_reader(ByteReader bytes, const ReaderOptions& options,
                                             FileFormat format);
std::unique_ptr<EventReader> open_text_reader(ByteReader bytes, const ReaderOptions& options);
std::unique_ptr<EventReader> open_dat_reader(ByteReader bytes, const ReaderOptions& options);
std::unique_ptr<EventReader> open_aedat2_reader(ByteReader bytes, const ReaderOptions& options);
std::unique_ptr<EventReader> open_aedat3_reader(ByteReader bytes, const ReaderOptions& options);
std::unique_ptr<EventReader> open_aedat4_reader(ByteReader bytes, const ReaderOptions& options);
std::unique_ptr<EventReader> open_rosbag1_reader(ByteReader bytes, const ReaderOptions& options);
std::unique_ptr<EventReader> open_mcap_reader(ByteReader bytes, const ReaderOptions& options);
std::unique_ptr<EventReader> open_rosbag2_sqlite_reader(ByteReader bytes,
                                                        const ReaderOptions& options);
/// `inner` itself, or with ReaderOptions::reorder_us its events put back in time order.
std::unique_ptr<EventReader> reorder_events(std::unique_ptr<EventReader> inner,
                                            const ReaderOptions& options);

}  // namespace evmocap::io::detail
