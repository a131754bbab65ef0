// bake_record: what makes a bake incremental and visible to build systems (docs/pipeline.md). Every file
// a bake reads is noted, with its XXH3-128 hash, on the thread that runs the bake; each output carries
// a record of them (the `kiln:record` EXR attribute or PNG text chunk, `asset.extras` of a glTF): kiln's
// version, the hash of the request's options and the hash of every input, with paths relative to the
// output's folder, so that a file holds no absolute path and is the same on every machine. A rerun
// reads the records of the existing outputs and bakes only when one differs; `--depfile` lists the
// same files for Make and Ninja.
#pragma once

#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "kiln/kiln.h"

namespace kiln {

inline constexpr const char* kRecordAttribute = "kiln:record";

// Notes a file the running bake read (a no-op on a thread with no ScopedBakeRecord). Hashes it.
void note_input_file(const std::filesystem::path& path);

// hash_file(path), from the running bake's record when the file was noted (each input is read for its
// hash once).
std::string input_file_hash(const std::filesystem::path& path);

// The record of the bake that runs on this thread, from construction to destruction.
class ScopedBakeRecord {
 public:
  explicit ScopedBakeRecord(const BakeRequest& request);
  ~ScopedBakeRecord();
  ScopedBakeRecord(const ScopedBakeRecord&) = delete;
  ScopedBakeRecord& operator=(const ScopedBakeRecord&) = delete;

  // Every file noted, in the order first read.
  const std::vector<std::filesystem::path>& files() const { return files_; }
  // The record written into `output` (empty if none was).
  std::string written_record(const std::filesystem::path& output) const;

 private:
  friend void note_input_file(const std::filesystem::path& path);
  friend std::string input_file_hash(const std::filesystem::path& path);
  friend std::string bake_record_for(const std::filesystem::path& output);
  const BakeRequest& request_;
  std::vector<std::filesystem::path> files_;
  std::vector<std::string> hashes_;
  std::map<std::string, std::string> written_;  // output path -> record
  ScopedBakeRecord* previous_ = nullptr;
};

// The record (compact JSON) for `output` of the bake on this thread, from the files noted so far;
// empty outside a bake. Writers call it as they create their file.
std::string bake_record_for(const std::filesystem::path& output);

// Every file the request writes (maps, frames, solids, the mesh), in a fixed order.
std::vector<std::filesystem::path> output_paths(const BakeRequest& request);

// Whether every output exists and its record matches this request, this kiln and the inputs as they
// are now (each input re-hashed). `files`: the inputs of the records (for the depfile).
struct UpToDate {
  bool up_to_date = false;
  std::string reason;  // why it must be baked, or "every output's record matches"
  std::vector<std::filesystem::path> files;
};
UpToDate check_up_to_date(const BakeRequest& request);

// Sets the modification time of each output to now, so that a build system that compares times sees
// them newer than their inputs after a bake that had nothing to do.
void touch_outputs(const BakeRequest& request);

// A Make-style depfile "T1 T2: P1 P2 ..." (spaces, '#', '$' and '\' escaped as Make and Ninja read them),
// written atomically.
void write_depfile(const std::filesystem::path& depfile, const std::vector<std::filesystem::path>& targets,
                   const std::vector<std::filesystem::path>& prerequisites);
std::string depfile_escape(const std::string& path);

// What a recipe's summary says about the device it shared (src/bake.cpp).
std::string device_name(const SharedDevice& device);
std::size_t pipelines_compiled(const SharedDevice& device);
double pipeline_seconds(const SharedDevice& device);  // the driver's, creating them (VulkanContext)
double shared_device_seconds(const SharedDevice& device);  // creating its context; 0 before

}  // namespace kiln
