// Reader throughput, events/s on one core, decoding from memory (no disk in the loop).
// Inputs: the real recordings, and the real EVT 2.0 "sparklers" recording re-encoded by
// evmocap's writers, so that every format carries the same events.

#include <benchmark/benchmark.h>
#include <lz4frame.h>
#include <unistd.h>

#include <algorithm>
#include <cstring>
#include <evmocap/io/event_reader.hpp>
#include <evmocap/io/event_writer.hpp>
#include <filesystem>
#include <fstream>
#include <map>
#include <span>
#include <stdexcept>
#include <string>

namespace {

using namespace evmocap;
using namespace evmocap::io;

std::vector<std::uint8_t> read_file(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

std::filesystem::path real(const std::string& name) {
  return std::filesystem::path(EVMOCAP_REAL_DATA_DIR) / name;
}

/// The bytes of `events` written in `format`.
std::vector<std::uint8_t> encode(const EventRecording& recording, FileFormat format) {
  const auto path =
      std::filesystem::temp_directory_path() /
      ("evmocap-bench-" + std::to_string(::getpid()) + "." + std::string(to_string(format)));
  WriterOptions options;
  options.geometry = recording.info.geometry;
  const auto writer = open_event_writer(path, format, options);
  writer->write_triggers(recording.triggers);
  writer->write(recording.events);
  writer->close();
  std::vector<std::uint8_t> bytes = read_file(path);
  std::filesystem::remove(path);
  return bytes;
}

const EventRecording& sparklers() {
  static const EventRecording recording =
      read_all_events(real("prophesee-gen3-sparklers.evt2.raw"));
  return recording;
}

/// A worst case for EVT 3: every event on a new row at a new time, so no vector words.
const EventRecording& scattered() {
  static const EventRecording recording = [] {
    EventRecording r;
    r.info.geometry = SensorGeometry{1280, 720};
    std::uint32_t state = 1;
    std::int64_t t = 0;
    for (int i = 0; i < 2'000'000; ++i) {
      state = state * 1664525u + 1013904223u;
      t += (state >> 30) & 1u;
      r.events.push_back(Event{t, static_cast<std::uint16_t>((state >> 8) % 1280),
                               static_cast<std::uint16_t>((state >> 19) % 720),
                               static_cast<std::uint8_t>(state & 1u)});
    }
    return r;
  }();
  return recording;
}

/// A high-rate scene, as a 1280x720 sensor sees fast motion: vertical edges sweeping across the
/// image, each firing a run of neighbouring pixels on a row at once (what EVT 3.0's vector words
/// are for).
const EventRecording& moving_edges() {
  static const EventRecording recording = [] {
    EventRecording r;
    r.info.geometry = SensorGeometry{1280, 720};
    std::uint32_t state = 7;
    for (std::int64_t t = 0; r.events.size() < 3'000'000; ++t) {
      for (int edge = 0; edge < 4; ++edge) {
        const int x0 = static_cast<int>((t * 3 + edge * 320) % 1240);
        for (int k = 0; k < 6; ++k) {
          state = state * 1664525u + 1013904223u;
          const auto y = static_cast<std::uint16_t>((state >> 8) % 720);
          const int length = 8 + static_cast<int>((state >> 20) % 24);
          for (int x = x0; x < x0 + length && x < 1280; ++x) {
            r.events.push_back(
                Event{t, static_cast<std::uint16_t>(x), y, static_cast<std::uint8_t>(edge & 1)});
          }
        }
      }
    }
    std::stable_sort(r.events.begin(), r.events.end(), [](const Event& a, const Event& b) {
      return a.t_us != b.t_us ? a.t_us < b.t_us : a.y < b.y;
    });
    return r;
  }();
  return recording;
}

const std::vector<std::uint8_t>& input(const std::string& name) {
  static std::map<std::string, std::vector<std::uint8_t>> cache;
  auto it = cache.find(name);
  if (it != cache.end()) return it->second;
  std::vector<std::uint8_t> bytes;
  if (name == "sparklers.evt3")
    bytes = encode(sparklers(), FileFormat::kEvt3);
  else if (name == "sparklers.aedat4")
    bytes = encode(sparklers(), FileFormat::kAedat4);
  else if (name == "sparklers.txt")
    bytes = encode(sparklers(), FileFormat::kText);
  else if (name == "sparklers.dat")
    bytes = encode(sparklers(), FileFormat::kDat);
  else if (name == "scattered.evt3")
    bytes = encode(scattered(), FileFormat::kEvt3);
  else if (name == "scattered.evt2")
    bytes = encode(scattered(), FileFormat::kEvt2);
  else if (name == "edges.evt3")
    bytes = encode(moving_edges(), FileFormat::kEvt3);
  else if (name == "camera.evt3")
    bytes = encode(read_all_events(real("ros1-eventpacket-evt3.bag")), FileFormat::kEvt3);
  else
    bytes = read_file(real(name));
  return cache.emplace(name, std::move(bytes)).first->second;
}

void decode(benchmark::State& state, const std::string& name, FileFormat format, bool simd = true,
            bool decompress_ahead = true) {
  const std::vector<std::uint8_t>& bytes = input(name);
  ReaderOptions options;
  options.format = format;
  options.simd = simd;
  options.decompress_ahead = decompress_ahead;
  std::uint64_t events = 0;
  for (auto _ : state) {
    auto reader = open_event_reader(ByteReader::from_memory(bytes, name), options);
    std::uint64_t n = 0;
    while (const auto batch = reader->next()) {
      n += batch->events.size();
      benchmark::DoNotOptimize(batch->events.data());
    }
    events += n;
    benchmark::DoNotOptimize(n);
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(events));
  state.SetBytesProcessed(
      static_cast<std::int64_t>(bytes.size() * static_cast<std::size_t>(state.iterations())));
  state.counters["events_per_file"] =
      static_cast<double>(events) / static_cast<double>(state.iterations());
}

void BM_Evt3_Decode_Sparklers(benchmark::State& s) {
  decode(s, "sparklers.evt3", FileFormat::kEvt3);
}
void BM_Evt3_Decode_Scattered(benchmark::State& s) {
  decode(s, "scattered.evt3", FileFormat::kEvt3);
}
void BM_Evt3_Decode_MovingEdges(benchmark::State& s) {
  decode(s, "edges.evt3", FileFormat::kEvt3);
}
void BM_Evt3_Decode_CameraEvents(benchmark::State& s) {
  decode(s, "camera.evt3", FileFormat::kEvt3);
}
void BM_Evt3_Decode_SparklersScalar(benchmark::State& s) {
  decode(s, "sparklers.evt3", FileFormat::kEvt3, false);
}
void BM_Evt3_Decode_ScatteredScalar(benchmark::State& s) {
  decode(s, "scattered.evt3", FileFormat::kEvt3, false);
}
void BM_Evt3_Decode_MovingEdgesScalar(benchmark::State& s) {
  decode(s, "edges.evt3", FileFormat::kEvt3, false);
}
void BM_Evt3_Decode_CameraEventsScalar(benchmark::State& s) {
  decode(s, "camera.evt3", FileFormat::kEvt3, false);
}
void BM_Evt2_Decode_SparklersReal(benchmark::State& s) {
  decode(s, "prophesee-gen3-sparklers.evt2.raw", FileFormat::kEvt2);
}
void BM_Evt2_Decode_Scattered(benchmark::State& s) {
  decode(s, "scattered.evt2", FileFormat::kEvt2);
}
void BM_Aedat4Lz4_Decode_Sparklers(benchmark::State& s) {
  decode(s, "sparklers.aedat4", FileFormat::kAedat4);
}
void BM_Aedat4Lz4_Decode_Davis346Real(benchmark::State& s) {
  decode(s, "davis346-multistream.aedat4", FileFormat::kAedat4);
}
void BM_Aedat4Lz4_Decode_SparklersOneThread(benchmark::State& s) {
  decode(s, "sparklers.aedat4", FileFormat::kAedat4, true, false);
}
void BM_Aedat4Lz4_Decode_Davis346RealOneThread(benchmark::State& s) {
  decode(s, "davis346-multistream.aedat4", FileFormat::kAedat4, true, false);
}
void BM_Text_Decode_Sparklers(benchmark::State& s) {
  decode(s, "sparklers.txt", FileFormat::kText);
}
void BM_Text_Decode_SparklersPlainLines(benchmark::State& s) {
  decode(s, "sparklers.txt", FileFormat::kText, false);
}
void BM_Dat_Decode_Sparklers(benchmark::State& s) {
  decode(s, "sparklers.dat", FileFormat::kDat);
}
void BM_Rosbag1Evt3_Decode_Real(benchmark::State& s) {
  decode(s, "ros1-eventpacket-evt3.bag", FileFormat::kRosbag1);
}
void BM_McapLibcaerCmp_Decode_Real(benchmark::State& s) {
  decode(s, "ros2-eventpacket-libcaer.mcap", FileFormat::kRosbag2Mcap);
}

/// The LZ4 frames of a file's AEDAT 4 event packets (those that decompress to an `EVTS`
/// FlatBuffer), found by walking the packets after the IOHeader.
std::vector<std::span<const std::uint8_t>> aedat4_event_frames(
    const std::vector<std::uint8_t>& file, LZ4F_dctx* context) {
  auto u32 = [&](std::size_t at) {
    return std::uint32_t{file[at]} | std::uint32_t{file[at + 1]} << 8 |
           std::uint32_t{file[at + 2]} << 16 | std::uint32_t{file[at + 3]} << 24;
  };
  std::vector<std::span<const std::uint8_t>> frames;
  std::vector<std::uint8_t> out(1u << 24);
  for (std::size_t at = 14 + 4 + u32(14); at + 8 <= file.size();) {
    const std::size_t size = u32(at + 4);
    if (size == 0 || at + 8 + size > file.size()) break;
    const std::span<const std::uint8_t> frame(file.data() + at + 8, size);
    LZ4F_resetDecompressionContext(context);
    std::size_t out_size = out.size(), in_size = size;
    const std::size_t hint =
        LZ4F_decompress(context, out.data(), &out_size, frame.data(), &in_size, nullptr);
    if (!LZ4F_isError(hint) && out_size >= 12 && std::memcmp(out.data() + 8, "EVTS", 4) == 0)
      frames.push_back(frame);
    at += 8 + size;
  }
  return frames;
}

/// The ceiling of an AEDAT 4 reader: liblz4 decompressing the DAVIS346 file's event packets
/// into one reused buffer, nothing else. Items are the file's events, as for the reader.
void BM_Aedat4Lz4_Lz4Only_Davis346Real(benchmark::State& state) {
  const std::vector<std::uint8_t>& bytes = input("davis346-multistream.aedat4");
  const EventRecording recording = read_all_events(real("davis346-multistream.aedat4"));
  LZ4F_dctx* context = nullptr;
  if (LZ4F_isError(LZ4F_createDecompressionContext(&context, LZ4F_VERSION)))
    throw std::runtime_error("no LZ4 context");
  const auto frames = aedat4_event_frames(bytes, context);
  if (frames.size() != recording.counters.packets)
    throw std::runtime_error("event packets found differ from the reader's");
  std::vector<std::uint8_t> out(1u << 24);
  for (auto _ : state) {
    for (const auto& frame : frames) {
      LZ4F_resetDecompressionContext(context);
      std::size_t out_size = out.size(), in_size = frame.size();
      LZ4F_decompress(context, out.data(), &out_size, frame.data(), &in_size, nullptr);
      benchmark::DoNotOptimize(out.data());
    }
  }
  LZ4F_freeDecompressionContext(context);
  state.SetItemsProcessed(static_cast<std::int64_t>(recording.events.size()) *
                          static_cast<std::int64_t>(state.iterations()));
}

BENCHMARK(BM_Evt3_Decode_Sparklers)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Evt3_Decode_Scattered)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Evt3_Decode_MovingEdges)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Evt3_Decode_CameraEvents)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Evt3_Decode_SparklersScalar)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Evt3_Decode_ScatteredScalar)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Evt3_Decode_MovingEdgesScalar)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Evt3_Decode_CameraEventsScalar)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Evt2_Decode_SparklersReal)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Evt2_Decode_Scattered)->Unit(benchmark::kMillisecond);
// Wall-clock time: the AEDAT 4 reader decompresses on a helper thread, whose time the default
// (the calling thread's CPU time) would leave out.
BENCHMARK(BM_Aedat4Lz4_Decode_Sparklers)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Aedat4Lz4_Decode_Davis346Real)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Aedat4Lz4_Decode_SparklersOneThread)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Aedat4Lz4_Decode_Davis346RealOneThread)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Aedat4Lz4_Lz4Only_Davis346Real)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Text_Decode_Sparklers)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Text_Decode_SparklersPlainLines)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Dat_Decode_Sparklers)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Rosbag1Evt3_Decode_Real)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_McapLibcaerCmp_Decode_Real)->Unit(benchmark::kMillisecond);
/// A file on disk (the page cache warm) of the first `events` events of the sparklers
/// recording in `format`: what a dataset loader opens thousands of (N-Cars: 24,000 DAT files
/// of a few thousand events; a 618 KB Gen4.1 EVT 3.0 clip).
const std::filesystem::path& small_file(FileFormat format, std::size_t events) {
  static std::map<std::pair<int, std::size_t>, std::filesystem::path> files;
  const auto key = std::make_pair(static_cast<int>(format), events);
  const auto it = files.find(key);
  if (it != files.end()) return it->second;
  EventRecording part;
  part.info.geometry = sparklers().info.geometry;
  part.events.assign(sparklers().events.begin(),
                     sparklers().events.begin() + static_cast<std::ptrdiff_t>(events));
  const auto path = std::filesystem::temp_directory_path() /
                    ("evmocap-bench-small-" + std::to_string(::getpid()) + "-" +
                     std::to_string(events) + "." + std::string(to_string(format)));
  const std::vector<std::uint8_t> bytes = encode(part, format);
  std::ofstream(path, std::ios::binary)
      .write(reinterpret_cast<const char*>(bytes.data()),
             static_cast<std::streamsize>(bytes.size()));
  std::atexit([] {
    for (const auto& [k, file] : files) std::filesystem::remove(file);
  });
  return files.emplace(key, path).first->second;
}

/// Opening a small file by its path (format detection included) and decoding all of it: the
/// cost per file of a dataset loader.
void open_and_decode(benchmark::State& state, FileFormat format, std::size_t events) {
  const std::filesystem::path& path = small_file(format, events);
  std::uint64_t decoded = 0;
  for (auto _ : state) {
    auto reader = open_event_reader(path);
    while (const auto batch = reader->next()) {
      decoded += batch->events.size();
      benchmark::DoNotOptimize(batch->events.data());
    }
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(decoded));
  state.counters["file_bytes"] = static_cast<double>(std::filesystem::file_size(path));
}
void BM_OpenDecode_Evt3_618KB(benchmark::State& s) {
  open_and_decode(s, FileFormat::kEvt3, 150'000);
}
void BM_OpenDecode_Evt3_4kEvents(benchmark::State& s) {
  open_and_decode(s, FileFormat::kEvt3, 4'000);
}
void BM_OpenDecode_Evt2_4kEvents(benchmark::State& s) {
  open_and_decode(s, FileFormat::kEvt2, 4'000);
}
void BM_OpenDecode_Dat_4kEvents(benchmark::State& s) {
  open_and_decode(s, FileFormat::kDat, 4'000);
}
BENCHMARK(BM_OpenDecode_Evt3_618KB)->Unit(benchmark::kMicrosecond)->UseRealTime();
BENCHMARK(BM_OpenDecode_Evt3_4kEvents)->Unit(benchmark::kMicrosecond)->UseRealTime();
BENCHMARK(BM_OpenDecode_Evt2_4kEvents)->Unit(benchmark::kMicrosecond)->UseRealTime();
BENCHMARK(BM_OpenDecode_Dat_4kEvents)->Unit(benchmark::kMicrosecond)->UseRealTime();

// Writers, for scale.
void encode_bench(benchmark::State& state, FileFormat format) {
  const EventRecording& recording = sparklers();
  for (auto _ : state) benchmark::DoNotOptimize(encode(recording, format).size());
  state.SetItemsProcessed(static_cast<std::int64_t>(recording.events.size() *
                                                    static_cast<std::size_t>(state.iterations())));
}
void BM_Evt3_Encode_Sparklers(benchmark::State& s) {
  encode_bench(s, FileFormat::kEvt3);
}
void BM_Aedat4Lz4_Encode_Sparklers(benchmark::State& s) {
  encode_bench(s, FileFormat::kAedat4);
}
void BM_Text_Encode_Sparklers(benchmark::State& s) {
  encode_bench(s, FileFormat::kText);
}
BENCHMARK(BM_Evt3_Encode_Sparklers)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Aedat4Lz4_Encode_Sparklers)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Text_Encode_Sparklers)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
