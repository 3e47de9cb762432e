#include <dlfcn.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <evmocap/core/error.hpp>
#include <evmocap/eval/video.hpp>
#include <type_traits>
#include <vector>

extern "C" {
#include <libavcodec/avcodec.h>
#include <libavcodec/version_major.h>
#include <libavformat/avformat.h>
#include <libavformat/version_major.h>
#include <libavutil/imgutils.h>
#include <libavutil/log.h>
#include <libavutil/opt.h>
#include <libavutil/version.h>
#include <libswscale/swscale.h>
#include <libswscale/version_major.h>
}

namespace evmocap::eval {

namespace {

// FFmpeg is loaded when the first video is written, not at start: its libraries and theirs
// would otherwise add some 25 MB to every evmocap command's memory.
struct FfmpegApi {
  decltype(&::avformat_alloc_output_context2) avformat_alloc_output_context2{nullptr};
  decltype(&::avformat_new_stream) avformat_new_stream{nullptr};
  decltype(&::avio_open) avio_open{nullptr};
  decltype(&::avformat_write_header) avformat_write_header{nullptr};
  decltype(&::av_interleaved_write_frame) av_interleaved_write_frame{nullptr};
  decltype(&::av_write_trailer) av_write_trailer{nullptr};
  decltype(&::avio_closep) avio_closep{nullptr};
  decltype(&::avformat_free_context) avformat_free_context{nullptr};
  decltype(&::avcodec_find_encoder_by_name) avcodec_find_encoder_by_name{nullptr};
  decltype(&::avcodec_find_encoder) avcodec_find_encoder{nullptr};
  decltype(&::avcodec_alloc_context3) avcodec_alloc_context3{nullptr};
  decltype(&::avcodec_open2) avcodec_open2{nullptr};
  decltype(&::avcodec_parameters_from_context) avcodec_parameters_from_context{nullptr};
  decltype(&::avcodec_send_frame) avcodec_send_frame{nullptr};
  decltype(&::avcodec_receive_packet) avcodec_receive_packet{nullptr};
  decltype(&::av_packet_rescale_ts) av_packet_rescale_ts{nullptr};
  decltype(&::av_packet_alloc) av_packet_alloc{nullptr};
  decltype(&::av_packet_free) av_packet_free{nullptr};
  decltype(&::avcodec_free_context) avcodec_free_context{nullptr};
  decltype(&::av_strerror) av_strerror{nullptr};
  decltype(&::av_opt_set) av_opt_set{nullptr};
  decltype(&::av_frame_alloc) av_frame_alloc{nullptr};
  decltype(&::av_frame_get_buffer) av_frame_get_buffer{nullptr};
  decltype(&::av_frame_make_writable) av_frame_make_writable{nullptr};
  decltype(&::av_frame_free) av_frame_free{nullptr};
  decltype(&::av_log_set_level) av_log_set_level{nullptr};
  decltype(&::sws_getContext) sws_getContext{nullptr};
  decltype(&::sws_scale) sws_scale{nullptr};
  decltype(&::sws_freeContext) sws_freeContext{nullptr};
};

std::string soname(const char* library, int major) {
  return std::string("lib") + library + ".so." + std::to_string(major);
}

const FfmpegApi& ffmpeg() {
  static const FfmpegApi loaded = [] {
    FfmpegApi api;
    const auto open = [](const std::string& name) {
      void* handle = ::dlopen(name.c_str(), RTLD_NOW | RTLD_LOCAL);
      if (handle == nullptr)
        throw IoError("cannot load " + name + " for MP4 output (" + ::dlerror() +
                      "); install FFmpeg's libraries or use --no-mp4");
      return handle;
    };
    void* avutil = open(soname("avutil", LIBAVUTIL_VERSION_MAJOR));
    void* swscale = open(soname("swscale", LIBSWSCALE_VERSION_MAJOR));
    void* avcodec = open(soname("avcodec", LIBAVCODEC_VERSION_MAJOR));
    void* avformat = open(soname("avformat", LIBAVFORMAT_VERSION_MAJOR));
    const auto bind = [](auto& function, void* handle, const char* name) {
      void* symbol = ::dlsym(handle, name);
      if (symbol == nullptr) throw IoError(std::string("FFmpeg lacks ") + name);
      function = reinterpret_cast<std::remove_reference_t<decltype(function)>>(symbol);
    };
    bind(api.avformat_alloc_output_context2, avformat, "avformat_alloc_output_context2");
    bind(api.avformat_new_stream, avformat, "avformat_new_stream");
    bind(api.avio_open, avformat, "avio_open");
    bind(api.avformat_write_header, avformat, "avformat_write_header");
    bind(api.av_interleaved_write_frame, avformat, "av_interleaved_write_frame");
    bind(api.av_write_trailer, avformat, "av_write_trailer");
    bind(api.avio_closep, avformat, "avio_closep");
    bind(api.avformat_free_context, avformat, "avformat_free_context");
    bind(api.avcodec_find_encoder_by_name, avcodec, "avcodec_find_encoder_by_name");
    bind(api.avcodec_find_encoder, avcodec, "avcodec_find_encoder");
    bind(api.avcodec_alloc_context3, avcodec, "avcodec_alloc_context3");
    bind(api.avcodec_open2, avcodec, "avcodec_open2");
    bind(api.avcodec_parameters_from_context, avcodec, "avcodec_parameters_from_context");
    bind(api.avcodec_send_frame, avcodec, "avcodec_send_frame");
    bind(api.avcodec_receive_packet, avcodec, "avcodec_receive_packet");
    bind(api.av_packet_rescale_ts, avcodec, "av_packet_rescale_ts");
    bind(api.av_packet_alloc, avcodec, "av_packet_alloc");
    bind(api.av_packet_free, avcodec, "av_packet_free");
    bind(api.avcodec_free_context, avcodec, "avcodec_free_context");
    bind(api.av_strerror, avutil, "av_strerror");
    bind(api.av_opt_set, avutil, "av_opt_set");
    bind(api.av_frame_alloc, avutil, "av_frame_alloc");
    bind(api.av_frame_get_buffer, avutil, "av_frame_get_buffer");
    bind(api.av_frame_make_writable, avutil, "av_frame_make_writable");
    bind(api.av_frame_free, avutil, "av_frame_free");
    bind(api.av_log_set_level, avutil, "av_log_set_level");
    bind(api.sws_getContext, swscale, "sws_getContext");
    bind(api.sws_scale, swscale, "sws_scale");
    bind(api.sws_freeContext, swscale, "sws_freeContext");
    return api;
  }();
  return loaded;
}

}  // namespace

struct Mp4Writer::Impl {
  std::string path;
  std::string codec_name;
  int width{0};
  int height{0};
  AVFormatContext* format{nullptr};
  AVCodecContext* encoder{nullptr};
  AVStream* stream{nullptr};
  AVFrame* frame{nullptr};
  AVPacket* packet{nullptr};
  SwsContext* scaler{nullptr};
  std::int64_t next_pts{0};
  bool header_written{false};
  bool closed{false};

  [[noreturn]] void fail(const std::string& what, int code) const {
    char message[AV_ERROR_MAX_STRING_SIZE] = {};
    ffmpeg().av_strerror(code, message, sizeof message);
    throw IoError(what + ": " + message, path);
  }

  // Sends a frame (or nullptr to flush) and writes every packet the encoder gives back.
  void encode(AVFrame* input) {
    int status = ffmpeg().avcodec_send_frame(encoder, input);
    if (status < 0) fail("cannot encode a frame", status);
    while (true) {
      status = ffmpeg().avcodec_receive_packet(encoder, packet);
      if (status == AVERROR(EAGAIN) || status == AVERROR_EOF) return;
      if (status < 0) fail("cannot encode a frame", status);
      ffmpeg().av_packet_rescale_ts(packet, encoder->time_base, stream->time_base);
      packet->stream_index = stream->index;
      status = ffmpeg().av_interleaved_write_frame(format, packet);
      if (status < 0) fail("cannot write a frame", status);
    }
  }

  ~Impl() {
    ffmpeg().sws_freeContext(scaler);
    ffmpeg().av_packet_free(&packet);
    ffmpeg().av_frame_free(&frame);
    ffmpeg().avcodec_free_context(&encoder);
    if (format != nullptr) {
      if (format->pb != nullptr) ffmpeg().avio_closep(&format->pb);
      ffmpeg().avformat_free_context(format);
    }
  }
};

Mp4Writer::Mp4Writer(const std::filesystem::path& path, int width_px, int height_px,
                     double frames_per_s)
    : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.path = path.string();
  // Errors come back as exceptions; FFmpeg's own log lines would reach the user's terminal.
  ffmpeg().av_log_set_level(AV_LOG_QUIET);
  if (width_px <= 0 || height_px <= 0) throw ConfigError("video", "the picture size must be > 0");
  if (!(frames_per_s > 0.0)) throw ConfigError("fps", "must be > 0");
  m.width = width_px;
  m.height = height_px;
  int status = ffmpeg().avformat_alloc_output_context2(&m.format, nullptr, "mp4", m.path.c_str());
  if (status < 0 || m.format == nullptr) m.fail("cannot set up an MP4 file", status);
  const AVCodec* codec = ffmpeg().avcodec_find_encoder_by_name("libx264");
  if (codec == nullptr) codec = ffmpeg().avcodec_find_encoder(AV_CODEC_ID_MPEG4);
  if (codec == nullptr) throw IoError("this FFmpeg build has neither libx264 nor mpeg4", m.path);
  m.codec_name = codec->name;
  m.stream = ffmpeg().avformat_new_stream(m.format, nullptr);
  m.encoder = ffmpeg().avcodec_alloc_context3(codec);
  if (m.stream == nullptr || m.encoder == nullptr) throw IoError("out of memory", m.path);
  m.encoder->width = width_px + (width_px % 2);  // 4:2:0 needs even sizes
  m.encoder->height = height_px + (height_px % 2);
  m.encoder->pix_fmt = AV_PIX_FMT_YUV420P;
  const int rate = std::max(1, static_cast<int>(std::lround(frames_per_s)));
  m.encoder->time_base = AVRational{1, rate};
  m.encoder->framerate = AVRational{rate, 1};
  m.encoder->gop_size = 2 * rate;
  if (m.codec_name == "libx264") {
    ffmpeg().av_opt_set(m.encoder->priv_data, "preset", "veryfast", 0);
    ffmpeg().av_opt_set(m.encoder->priv_data, "crf", "20", 0);
  } else {
    m.encoder->bit_rate = 4'000'000;
  }
  if ((m.format->oformat->flags & AVFMT_GLOBALHEADER) != 0)
    m.encoder->flags |= AV_CODEC_FLAG_GLOBAL_HEADER;
  status = ffmpeg().avcodec_open2(m.encoder, codec, nullptr);
  if (status < 0) m.fail("cannot open the " + m.codec_name + " encoder", status);
  status = ffmpeg().avcodec_parameters_from_context(m.stream->codecpar, m.encoder);
  if (status < 0) m.fail("cannot set up the video stream", status);
  m.stream->time_base = m.encoder->time_base;
  status = ffmpeg().avio_open(&m.format->pb, m.path.c_str(), AVIO_FLAG_WRITE);
  if (status < 0) m.fail("cannot create", status);
  status = ffmpeg().avformat_write_header(m.format, nullptr);
  if (status < 0) m.fail("cannot write the MP4 header", status);
  m.header_written = true;
  m.frame = ffmpeg().av_frame_alloc();
  m.packet = ffmpeg().av_packet_alloc();
  if (m.frame == nullptr || m.packet == nullptr) throw IoError("out of memory", m.path);
  m.frame->format = m.encoder->pix_fmt;
  m.frame->width = m.encoder->width;
  m.frame->height = m.encoder->height;
  status = ffmpeg().av_frame_get_buffer(m.frame, 0);
  if (status < 0) m.fail("cannot allocate a video frame", status);
  m.scaler = ffmpeg().sws_getContext(m.encoder->width, m.encoder->height, AV_PIX_FMT_RGB24,
                                     m.encoder->width, m.encoder->height, AV_PIX_FMT_YUV420P,
                                     SWS_BILINEAR, nullptr, nullptr, nullptr);
  if (m.scaler == nullptr) throw IoError("cannot set up the colour conversion", m.path);
}

Mp4Writer::~Mp4Writer() {
  try {
    if (impl_ && !impl_->closed) close();
  } catch (const Error&) {
    // A destructor cannot report; close() does.
  }
}

void Mp4Writer::write(const RgbImage& picture) {
  Impl& m = *impl_;
  if (m.closed) throw IoError("the video is already closed", m.path);
  if (picture.width != m.width || picture.height != m.height)
    throw ConfigError("video", "every frame must be " + std::to_string(m.width) + "x" +
                                   std::to_string(m.height) + ", got " +
                                   std::to_string(picture.width) + "x" +
                                   std::to_string(picture.height));
  // The picture padded to the encoder's even size, repeating the last column and row.
  const int w = m.encoder->width;
  const int h = m.encoder->height;
  std::vector<std::uint8_t> rgb(static_cast<std::size_t>(w) * static_cast<std::size_t>(h) * 3);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const std::size_t from = picture.offset(std::min(x, m.width - 1), std::min(y, m.height - 1));
      const std::size_t to = (static_cast<std::size_t>(y) * static_cast<std::size_t>(w) +
                              static_cast<std::size_t>(x)) *
                             3;
      std::copy_n(&picture.pixels[from], 3, &rgb[to]);
    }
  int status = ffmpeg().av_frame_make_writable(m.frame);
  if (status < 0) m.fail("cannot reuse the video frame", status);
  const std::uint8_t* source[1] = {rgb.data()};
  const int source_stride[1] = {3 * w};
  ffmpeg().sws_scale(m.scaler, source, source_stride, 0, h, m.frame->data, m.frame->linesize);
  m.frame->pts = m.next_pts++;
  m.encode(m.frame);
}

void Mp4Writer::close() {
  Impl& m = *impl_;
  if (m.closed) return;
  m.closed = true;
  m.encode(nullptr);
  const int status = ffmpeg().av_write_trailer(m.format);
  if (status < 0) m.fail("cannot finish the MP4 file", status);
  ffmpeg().avio_closep(&m.format->pb);
}

const std::string& Mp4Writer::codec() const {
  return impl_->codec_name;
}

}  // namespace evmocap::eval
