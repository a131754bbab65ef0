// output_file: outputs that appear atomically and only when complete.
#include "output_file.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <mutex>
#include <shared_mutex>
#include <cerrno>
#include <cstring>
#include <random>

#include "failure.h"

namespace kiln {

namespace fs = std::filesystem;

namespace {

// Held shared while files are put in place, exclusively by exit_unless_files_placed.
std::shared_mutex placing_mutex;
std::atomic<bool> placing_began{false};
struct Placing {
  Placing() : lock(placing_mutex) { placing_began = true; }
  std::shared_lock<std::shared_mutex> lock;
};

fs::path folder_of(const fs::path& destination) {
  fs::path folder = destination.parent_path();
  return folder.empty() ? fs::path(".") : folder;
}

std::string errno_text(int error) { return std::strerror(error); }

// A hidden name beside the destination, unique to this process and call.
fs::path temporary_name(const fs::path& destination) {
  static thread_local std::mt19937_64 random{std::random_device{}()};
  char suffix[32];
  std::snprintf(suffix, sizeof suffix, ".%d.%016llx.tmp", int(getpid()),
                static_cast<unsigned long long>(random()));
  return folder_of(destination) / ("." + destination.filename().string() + suffix);
}

thread_local ScopedCommit* active_commit = nullptr;

// A finished file's data (`fd`: unnamed, or at `named_temporary` where the file system lacks
// O_TMPFILE) made visible as `destination`: linked under a hidden name, closed, then renamed over the
// destination in one step. Closes `fd` either way; a failure removes the hidden file.
void place(int fd, const fs::path& named_temporary, const fs::path& destination) {
  const std::string name = destination.string();
  fs::path hidden = named_temporary;
  auto give_up = [&](const std::string& what, int error) {
    if (fd >= 0) ::close(fd);
    std::error_code ec;
    if (!hidden.empty()) fs::remove(hidden, ec);
    fail(ErrorCode::output, name, what + " (" + errno_text(error) + ")");
  };
  if (hidden.empty()) {
    const fs::path linked = temporary_name(destination);
    const std::string proc = "/proc/self/fd/" + std::to_string(fd);
    if (::linkat(AT_FDCWD, proc.c_str(), AT_FDCWD, linked.c_str(), AT_SYMLINK_FOLLOW) != 0)
      give_up("cannot link the finished file into its folder", errno);
    hidden = linked;
  }
  const int closed = ::close(fd);
  const int close_error = errno;
  fd = -1;
  if (closed != 0) give_up("closing the finished file failed", close_error);
  if (std::rename(hidden.c_str(), destination.c_str()) != 0) give_up("cannot rename the finished file into place", errno);
}

// A file's data that will not be placed, dropped: its descriptor closed (an unnamed file vanishes), its
// named temporary (without O_TMPFILE) removed.
void drop(int& fd, fs::path& named_temporary) {
  if (fd >= 0) ::close(fd);
  fd = -1;
  if (!named_temporary.empty()) {
    std::error_code ec;
    fs::remove(named_temporary, ec);
    named_temporary.clear();
  }
}

}  // namespace

ScopedCommit::ScopedCommit() : previous_(active_commit) { active_commit = this; }

ScopedCommit::~ScopedCommit() {
  if (active_commit == this) active_commit = previous_;
  for (Finished& f : finished_) drop(f.fd, f.named_temporary);
}

bool ScopedCommit::active() { return active_commit != nullptr; }


void exit_unless_files_placed(int code, const char* message) {
  const std::unique_lock lock(placing_mutex);
  if (placing_began) return;
  std::fflush(stdout);  // what was printed stays (std::_Exit flushes nothing)
  std::fputs(message, stderr);
  std::_Exit(code);
}

void exit_once_placing_done(int code, const char* message) {
  const std::unique_lock lock(placing_mutex);
  std::fflush(stdout);
  std::fputs(message, stderr);
  std::_Exit(code);
}

void ScopedCommit::commit() {
  if (active_commit == this) active_commit = previous_;  // files finished from here on are their own
  const Placing scope;
  std::vector<Finished> files = std::move(finished_);
  finished_.clear();
  for (std::size_t i = 0; i < files.size(); ++i) {
    try {
      place(files[i].fd, files[i].named_temporary, files[i].destination);
    } catch (const Failure&) {
      finished_.assign(files.begin() + std::ptrdiff_t(i + 1), files.end());  // discarded by the destructor
      throw;
    }
  }
}

void check_output_location(const fs::path& destination) {
  const std::string name = destination.string();
  if (destination.filename().empty())
    fail(ErrorCode::output, name, "is a folder name, not a file name; give the output's file name");
  fs::path folder = folder_of(destination);
  std::error_code ec;
  if (!fs::exists(folder, ec))
    fail(ErrorCode::output, name,
         "its folder " + folder.string() + " does not exist; create it first (mkdir -p " + folder.string() + ")");
  if (!fs::is_directory(folder, ec))
    fail(ErrorCode::output, name, "its folder " + folder.string() + " is not a folder");
  if (access(folder.c_str(), W_OK | X_OK) != 0)
    fail(ErrorCode::output, name,
         "its folder " + folder.string() + " is not writable (" + errno_text(errno) + "); choose another output");
  if (fs::is_directory(destination, ec))
    fail(ErrorCode::output, name, "is a folder; give the output's file name");
}

OutputFile::OutputFile(fs::path destination) : destination_(std::move(destination)) {
  check_output_location(destination_);
  const fs::path folder = folder_of(destination_);
  fd_ = ::open(folder.c_str(), O_TMPFILE | O_RDWR | O_CLOEXEC, 0666);
  if (fd_ < 0) {
    // No O_TMPFILE on this file system: fall back to a hidden named temporary.
    named_temporary_ = temporary_name(destination_);
    fd_ = ::open(named_temporary_.c_str(), O_CREAT | O_EXCL | O_RDWR | O_CLOEXEC, 0666);
    if (fd_ < 0) {
      int error = errno;
      named_temporary_.clear();
      fail(ErrorCode::output, destination_.string(), "cannot create a file in " + folder.string() + " (" +
                                                         errno_text(error) + "); choose another output");
    }
  }
}

OutputFile::~OutputFile() {
  if (!committed_) discard();
}

void OutputFile::discard() { drop(fd_, named_temporary_); }

void OutputFile::write_at(std::uint64_t offset, const void* data, std::size_t size) {
  const char* bytes = static_cast<const char*>(data);
  while (size > 0) {
    ssize_t n = ::pwrite(fd_, bytes, size, static_cast<off_t>(offset));
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0)
      fail(ErrorCode::output, destination_.string(),
           "writing failed (" + errno_text(n < 0 ? errno : ENOSPC) + "); free space or choose another output");
    bytes += n;
    offset += static_cast<std::uint64_t>(n);
    size -= static_cast<std::size_t>(n);
    size_ = std::max(size_, offset);
  }
}

std::filesystem::path OutputFile::readable_path() const {
  if (!named_temporary_.empty()) return named_temporary_;
  return "/proc/self/fd/" + std::to_string(fd_);
}

void OutputFile::commit() {
  if (active_commit) {  // placed when the scope commits; until then the data keeps no name
    active_commit->finished_.push_back({fd_, named_temporary_, destination_});
    fd_ = -1;
    named_temporary_.clear();
    committed_ = true;
    return;
  }
  const int fd = fd_;
  fd_ = -1;
  const Placing scope;
  place(fd, named_temporary_, destination_);
  named_temporary_.clear();
  committed_ = true;
}

}  // namespace kiln
