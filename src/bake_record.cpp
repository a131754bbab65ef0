// bake_record: the inputs a bake read, the record each output carries, the incremental check and the
// depfile (docs/pipeline.md).
#include "bake_record.h"

#include <cstring>
#include <fstream>
#include <set>
#include <system_error>

#include <nlohmann/json.hpp>

#include "failure.h"
#include "hash.h"
#include "image_read.h"
#include "kiln_version.h"
#include "output_file.h"
#include "file_names.h"

namespace kiln {
namespace {

namespace fs = std::filesystem;

thread_local ScopedBakeRecord* active_record = nullptr;

fs::path absolute_normal(const fs::path& p) {
  std::error_code ec;
  return fs::absolute(p, ec).lexically_normal();
}

// `p` relative to `folder`, '/'-separated: what a record stores instead of an absolute path.
std::string relative_to(const fs::path& p, const fs::path& folder) {
  if (p.empty()) return "";
  return absolute_normal(p).lexically_relative(absolute_normal(folder)).generic_string();
}

// A pattern or colour table named by a file rather than a built-in name.
bool names_file(const std::string& s) { return s.find('/') != std::string::npos || s.find('.') != std::string::npos; }

// Everything in the request that shapes the outputs' bytes, with input paths relative to `folder`. Not the
// device, validation, tiling (bit-identical whatever the split) or the command line.
std::string request_hash(const BakeRequest& r, const fs::path& folder) {
  auto rel = [&](const fs::path& p) { return relative_to(p, folder); };
  const SolidOptions& s = r.solid;
  nlohmann::json j = {
      {"mesh", rel(r.mesh_path)},
      {"uv_set", r.uv_set},
      {"node", r.node},
      {"recompute_tangents", r.recompute_tangents},
      {"height", rel(r.height_path)},
      {"analytic_height", r.analytic_height},
      {"height_channel", to_string(r.height_channel)},
      {"invert_height", r.invert_height},
      {"max_size", r.max_size},
      // Which outputs, and their types; not their names, so that a copy baked under another name is the
      // same file.
      {"normal_ts", lower_extension(r.normal_ts_path)},
      {"normal_os", lower_extension(r.normal_os_path)},
      {"normal_ws", lower_extension(r.normal_ws_path)},
      {"mesh_out", lower_extension(r.mesh_out_path)},
      {"frames", lower_extension(r.frames_path)},
      {"solid", lower_extension(r.solid_path)},
      {"volume", lower_extension(r.volume_path)},
      {"volume_resolution", r.volume_resolution},
      {"volume_bounds", r.volume_bounds},
      {"pattern", names_file(s.pattern) ? rel(s.pattern) : s.pattern},
      {"frequency", s.frequency},
      {"noise_frequency", s.noise_frequency},
      {"phase", s.phase},
      {"amplitude", s.amplitude},
      {"octaves", s.octaves},
      {"abs", s.absolute},
      {"colors", names_file(s.colors) ? rel(s.colors) : s.colors},
      {"space", to_string(s.space)},
      {"transform", s.transform},
      {"samples", r.samples},
      {"padding", r.padding},
      {"size", {r.output_width, r.output_height}},
      {"format", to_string(r.format)},
      {"compression", to_string(r.compression)},
      {"zip_level", r.zip_level},
      {"height_scale", r.height_scale},
      {"filter", to_string(r.filter)},
      {"wrap", to_string(r.wrap)},
      {"normal_y", to_string(r.normal_y)},
      {"encoding", to_string(r.encoding)},
      {"bitangent", to_string(r.bitangent)},
  };
  if (r.height_field) {
    const HeightField& f = *r.height_field;
    j["height_field"] = {f.width, f.height, hash_bytes(f.texels.data(), f.texels.size() * sizeof(float))};
  }
  const std::string text = j.dump();
  return hash_bytes(text.data(), text.size());
}

std::string read_gltf_record(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::string json_text = bytes;
  if (bytes.size() >= 20 && std::memcmp(bytes.data(), "glTF", 4) == 0) {
    std::uint32_t header[5];
    std::memcpy(header, bytes.data(), 20);
    if (header[3] > bytes.size() - 20) return "";
    json_text = bytes.substr(20, header[3]);
  }
  const nlohmann::json j = nlohmann::json::parse(json_text, nullptr, false);
  if (j.is_discarded() || !j.contains("asset") || !j["asset"].contains("extras")) return "";
  const nlohmann::json& extras = j["asset"]["extras"];
  if (!extras.is_object() || !extras.contains(kRecordAttribute) || !extras[kRecordAttribute].is_string()) return "";
  return extras[kRecordAttribute].get<std::string>();
}

// The record an existing output carries; empty when it has none or cannot be read.
std::string read_record(const fs::path& path) {
  try {
    const std::string e = lower_extension(path);
    if (e == ".gltf" || e == ".glb") return read_gltf_record(path);
    const std::unique_ptr<ImageReader> in = open_image(path, "output");
    const ImageAttribute* a = in->header().find(kRecordAttribute, ImageAttribute::Kind::string);
    return a ? a->text : "";
  } catch (const std::exception&) {
    return "";
  }
}

}  // namespace

void note_input_file(const fs::path& path) {
  ScopedBakeRecord* r = active_record;
  if (!r) return;
  for (const fs::path& f : r->files_)
    if (f == path) return;
  r->hashes_.push_back(hash_file(path));
  r->files_.push_back(path);
}

std::string input_file_hash(const fs::path& path) {
  if (const ScopedBakeRecord* r = active_record)
    for (std::size_t i = 0; i < r->files_.size(); ++i)
      if (r->files_[i] == path) return r->hashes_[i];
  return hash_file(path);
}

ScopedBakeRecord::ScopedBakeRecord(const BakeRequest& request) : request_(request), previous_(active_record) {
  active_record = this;
}
ScopedBakeRecord::~ScopedBakeRecord() { active_record = previous_; }

std::string ScopedBakeRecord::written_record(const fs::path& output) const {
  auto found = written_.find(output.string());
  return found == written_.end() ? "" : found->second;
}

std::string bake_record_for(const fs::path& output) {
  ScopedBakeRecord* r = active_record;
  if (!r) return "";
  const fs::path folder = absolute_normal(output).parent_path();
  nlohmann::json inputs = nlohmann::json::array();
  for (std::size_t i = 0; i < r->files_.size(); ++i) inputs.push_back({relative_to(r->files_[i], folder), r->hashes_[i]});
  const nlohmann::json j = {{"kiln", KILN_VERSION_STRING}, {"request", request_hash(r->request_, folder)}, {"inputs", inputs}};
  std::string text = j.dump();
  r->written_[output.string()] = text;
  return text;
}

std::vector<fs::path> output_paths(const BakeRequest& r) {
  std::vector<fs::path> out;
  for (const fs::path* p : {&r.normal_ts_path, &r.normal_os_path, &r.normal_ws_path, &r.frames_path, &r.solid_path, &r.volume_path,
                            &r.mesh_out_path})
    if (!p->empty()) out.push_back(*p);
  return out;
}

UpToDate check_up_to_date(const BakeRequest& request) {
  UpToDate u;
  const std::vector<fs::path> outputs = output_paths(request);
  if (outputs.empty()) return u.reason = "nothing to bake", u;
  std::set<std::string> seen;
  std::error_code ec;
  for (const fs::path& out : outputs) {
    if (!fs::exists(out, ec)) return u.reason = out.string() + " does not exist", u;
    const std::string text = read_record(out);
    const nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
    if (text.empty() || j.is_discarded() || !j.is_object() || !j.contains("inputs") || !j["inputs"].is_array())
      return u.reason = out.string() + " has no kiln:record", u;
    if (j.value("kiln", "") != KILN_VERSION_STRING)
      return u.reason = out.string() + " was baked by kiln " + j.value("kiln", "?"), u;
    const fs::path folder = absolute_normal(out).parent_path();
    if (j.value("request", "") != request_hash(request, folder))
      return u.reason = out.string() + " was baked with other options or inputs", u;
    for (const nlohmann::json& in : j["inputs"]) {
      if (!in.is_array() || in.size() != 2 || !in[0].is_string() || !in[1].is_string())
        return u.reason = out.string() + " has a malformed kiln:record", u;
      const fs::path rel = in[0].get<std::string>();
      // As the bake named it when it was given relative to the working folder, else absolute.
      fs::path file = (folder / rel).lexically_normal();
      const fs::path cwd_relative = file.lexically_relative(absolute_normal(fs::current_path(ec)));
      if (!cwd_relative.empty() && cwd_relative.native().rfind("..", 0) != 0) file = cwd_relative;
      std::string now;
      try {
        now = hash_file(file);
      } catch (const Failure&) {
        return u.reason = file.string() + " (an input) cannot be read", u;
      }
      if (now != in[1].get<std::string>()) return u.reason = file.string() + " changed", u;
      if (seen.insert(file.string()).second) u.files.push_back(file);
    }
  }
  u.up_to_date = true;
  u.reason = "every output's kiln:record matches its inputs and options";
  return u;
}

void touch_outputs(const BakeRequest& request) {
  for (const fs::path& out : output_paths(request)) {
    std::error_code ec;
    fs::last_write_time(out, fs::file_time_type::clock::now(), ec);
    if (ec) fail(ErrorCode::output, out.string(), "cannot set its modification time (" + ec.message() + ")");
  }
}

std::string depfile_escape(const std::string& path) {
  std::string s;
  for (std::size_t i = 0; i < path.size(); ++i) {
    const char c = path[i];
    if (c == ' ' || c == '#') {
      // Backslashes right before a space or '#' are doubled, then the character is escaped (GCC's rule,
      // which Make and Ninja's depfile parser undo).
      for (std::size_t k = i; k > 0 && path[k - 1] == '\\'; --k) s += '\\';
      s += '\\';
      s += c;
    } else if (c == '$') {
      s += "$$";
    } else {
      s += c;
    }
  }
  return s;
}

void write_depfile(const fs::path& depfile, const std::vector<fs::path>& targets,
                   const std::vector<fs::path>& prerequisites) {
  std::string text;
  for (const fs::path& t : targets) text += (text.empty() ? "" : " ") + depfile_escape(t.string());
  text += ":";
  for (const fs::path& p : prerequisites) text += " \\\n  " + depfile_escape(p.string());
  text += "\n";
  OutputFile file(depfile);
  file.write_at(0, text.data(), text.size());
  file.commit();
}

}  // namespace kiln
