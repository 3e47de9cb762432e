#pragma once

// What the CLI tells the user about a file beyond its events: skips and repairs as one warning
// line on stderr, and thousands separators for counts.

#include <cstdint>
#include <evmocap/io/event_reader.hpp>
#include <string>

namespace evmocap::cli {

/// @return n with thousands separators: 1,234,567.
std::string with_separators(std::uint64_t n);

/// @return `name` with every character but letters, digits, - and _ replaced by _ (for file
/// names made from body names).
std::string file_safe(const std::string& name);
/// @return the skips and repairs of a finished read, in words; empty when there were none.
std::string describe_skips(const io::ReadCounters& counters, const io::FileInfo& info);
/// @brief Prints describe_skips() as "evmocap: warning: FILE: ..." on stderr, if not empty.
void warn_skips(const std::string& file, const io::ReadCounters& counters,
                const io::FileInfo& info);

}  // namespace evmocap::cli
