// output_file: an output that appears under its name only when complete. Data goes to an unnamed
// file in the destination folder (O_TMPFILE), linked in and renamed over the destination by commit();
// a failed, cancelled or killed run leaves neither a partial output nor a temporary behind. Where
// the file system lacks O_TMPFILE, a hidden named temporary is used and removed on failure.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace kiln {

class OutputFile {
 public:
  // Throws Failure(ErrorCode::output) naming `destination` when its folder cannot take a file.
  explicit OutputFile(std::filesystem::path destination);
  ~OutputFile();  // discards the data unless committed
  OutputFile(const OutputFile&) = delete;
  OutputFile& operator=(const OutputFile&) = delete;

  // Writes `size` bytes at `offset`; throws Failure(ErrorCode::output) on a short write.
  void write_at(std::uint64_t offset, const void* data, std::size_t size);
  // Makes the file visible under its destination name, replacing any older file; inside a ScopedCommit,
  // when the scope commits.
  void commit();

  const std::filesystem::path& destination() const { return destination_; }
  // A path that opens the data written so far (/proc/self/fd/N of the unnamed file, or the named
  // temporary); valid until commit().
  std::filesystem::path readable_path() const;
  std::uint64_t size() const { return size_; }

 private:
  void discard();

  std::filesystem::path destination_;
  std::filesystem::path named_temporary_;  // only when O_TMPFILE is unavailable
  int fd_ = -1;
  std::uint64_t size_ = 0;
  bool committed_ = false;
};

// While one is in scope on a thread, OutputFile::commit() on that thread leaves its finished file to the
// scope, still unnamed: commit() puts them all in place, in the order they finished; a scope left without
// it (a failure, a cancel) drops them. So a bake with several outputs replaces all of them or none (but
// for a kill between two of the final renames), and a killed process leaves no file behind. Scopes nest:
// an inner one holds its own files.
class ScopedCommit {
 public:
  ScopedCommit();
  ~ScopedCommit();  // without commit(): every file finished in the scope is dropped
  ScopedCommit(const ScopedCommit&) = delete;
  ScopedCommit& operator=(const ScopedCommit&) = delete;

  // Puts every file finished in the scope in place, in order. Throws Failure(ErrorCode::output) naming
  // the file that could not be placed (those before it are in place, those after dropped).
  void commit();
  // Whether a scope is open on this thread (OutputFile::commit() leaves the rename to it).
  static bool active();

 private:
  friend class OutputFile;
  struct Finished {
    int fd = -1;                              // the data (unnamed: O_TMPFILE)
    std::filesystem::path named_temporary;    // or where it is, without O_TMPFILE
    std::filesystem::path destination;
  };
  std::vector<Finished> finished_;
  ScopedCommit* previous_ = nullptr;
};

// Checks, before any work, that `destination` could be created: its folder exists, is a folder
// and is writable. Throws Failure(ErrorCode::output).
void check_output_location(const std::filesystem::path& destination);

// Ends the process at once with `code` (std::_Exit), unless files are being or have been put in place
// (ScopedCommit::commit, OutputFile::commit): it waits for a placing that runs, and once any file is in
// place it returns, and the caller lets the work finish (a bake's remaining step is its report). For a
// watchdog that stops work which does not answer (kiln's cancellation, cli/main.cpp): no output is left
// half placed.
void exit_unless_files_placed(int code, const char* message);  // `message` printed to stderr first
// As exit_unless_files_placed, but it exits even after files were placed: for many bakes in one process
// (a recipe), where the finished bakes' files stay and the running ones' are dropped. It waits only for a
// placing that runs.
void exit_once_placing_done(int code, const char* message);

}  // namespace kiln
