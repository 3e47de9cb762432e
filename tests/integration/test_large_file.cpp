// Constant memory for any file size: `evmocap info` on a 2.1 GB EVT 3 file stays under 64 MB of
// resident memory and counts every event. (ctest label "large".)

#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <evmocap/io/event_writer.hpp>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

namespace {

struct ChildResult {
  int exit_code{-1};
  long max_rss_kb{0};
  std::string out;
};

ChildResult run_info(const std::string& file) {
  const std::string out_path = file + ".json";
  const pid_t pid = ::fork();
  if (pid == 0) {
    std::freopen(out_path.c_str(), "w", stdout);
    ::execl(EVMOCAP_BINARY, EVMOCAP_BINARY, "info", file.c_str(), "--json",
            static_cast<char*>(nullptr));
    ::_exit(127);
  }
  int status = 0;
  struct rusage usage {};
  ::wait4(pid, &status, 0, &usage);
  ChildResult result;
  result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  result.max_rss_kb = usage.ru_maxrss;
  std::ifstream in(out_path);
  result.out.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  std::filesystem::remove(out_path);
  return result;
}

TEST(LargeFile, InfoOnTwoGigabytesUsesConstantMemory) {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("evmocap-large-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::filesystem::path file = dir / "large.raw";
  constexpr std::uint64_t kTargetBytes = 2150ull << 20;  // 2.1 GB
  {
    evmocap::io::WriterOptions options;
    options.geometry = evmocap::SensorGeometry{1280, 720};
    const auto writer =
        evmocap::io::open_event_writer(file, evmocap::io::FileFormat::kEvt3, options);
    evmocap::EventBuffer batch(1 << 20);
    std::int64_t t = 0;
    std::uint32_t state = 12345;
    while (writer->bytes_written() < kTargetBytes) {
      for (evmocap::Event& e : batch) {
        state = state * 1664525u + 1013904223u;  // a cheap generator: scattered pixels
        t += (state >> 28) & 1u;
        e = evmocap::Event{t, static_cast<std::uint16_t>((state >> 8) % 1280),
                           static_cast<std::uint16_t>((state >> 18) % 720),
                           static_cast<std::uint8_t>(state & 1u)};
      }
      writer->write(batch);
    }
    writer->close();
    ASSERT_GT(std::filesystem::file_size(file), 2000ull << 20);
    const ChildResult result = run_info(file.string());
    ASSERT_EQ(result.exit_code, 0);
    const auto j = nlohmann::json::parse(result.out);
    EXPECT_EQ(j["events"].get<std::uint64_t>(), writer->events_written());
    EXPECT_EQ(j["width"], 1280);
    EXPECT_LT(result.max_rss_kb, 64 * 1024) << "peak resident memory of evmocap info, KiB";
    std::cout << "[ info ] " << std::filesystem::file_size(file) / 1000000 << " MB, "
              << writer->events_written() << " events, peak RSS " << result.max_rss_kb << " KiB\n";
  }
  std::filesystem::remove_all(dir);
}

}  // namespace
