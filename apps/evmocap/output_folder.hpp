#pragma once

// An output folder written completely or not at all: everything goes into a sibling temporary
// folder that replaces the target on commit() and is removed otherwise.

#include <unistd.h>

#include <evmocap/core/error.hpp>
#include <filesystem>
#include <string>

namespace evmocap::cli {

/// A sibling folder that becomes `target` on commit() and is removed otherwise.
class StagingFolder {
 public:
  /// @throws IoError when `target` is a file, or a non-empty folder and `force` is false.
  StagingFolder(std::filesystem::path target, bool force)
      : target_(std::move(target)), force_(force) {
    std::error_code error;
    if (std::filesystem::exists(target_, error) && !std::filesystem::is_directory(target_, error))
      throw IoError("exists and is not a folder", target_.string());
    if (std::filesystem::is_directory(target_, error) &&
        !std::filesystem::is_empty(target_, error) && !force_)
      throw IoError("folder exists and is not empty (use --force to replace it)", target_.string());
    path_ = target_;
    path_ += ".partial-" + std::to_string(::getpid());
    std::filesystem::remove_all(path_, error);
    if (!std::filesystem::create_directories(path_, error))
      throw IoError("cannot create folder: " + error.message(), path_.string());
  }
  ~StagingFolder() {
    std::error_code error;
    if (!committed_) std::filesystem::remove_all(path_, error);
  }
  StagingFolder(const StagingFolder&) = delete;
  StagingFolder& operator=(const StagingFolder&) = delete;

  [[nodiscard]] const std::filesystem::path& path() const { return path_; }
  void commit() {
    std::error_code error;
    if (std::filesystem::exists(target_, error)) std::filesystem::remove_all(target_, error);
    if (error) throw IoError("cannot replace: " + error.message(), target_.string());
    std::filesystem::rename(path_, target_, error);
    if (error)
      throw IoError("cannot move the output into place: " + error.message(), target_.string());
    committed_ = true;
  }

 private:
  std::filesystem::path target_;
  std::filesystem::path path_;
  bool force_;
  bool committed_{false};
};

}  // namespace evmocap::cli
