// report: the JSON report of a bake (docs/report.md).
#include <nlohmann/json.hpp>

#include "kiln/kiln.h"

namespace kiln {
namespace {

nlohmann::json device_json(const DeviceInfo& d) {
  return {
      {"index", d.index},
      {"name", d.name},
      {"type", d.type},
      {"driver", d.driver_name},
      {"driver_info", d.driver_info},
      {"api_version", d.api_version},
      {"vendor_id", d.vendor_id},
      {"device_id", d.device_id},
      {"limits",
       {{"max_workgroup_invocations", d.max_workgroup_invocations},
        {"max_workgroup_size", {d.max_workgroup_size[0], d.max_workgroup_size[1], d.max_workgroup_size[2]}},
        {"max_workgroup_count", {d.max_workgroup_count[0], d.max_workgroup_count[1], d.max_workgroup_count[2]}},
        {"subgroup_size", d.subgroup_size},
        {"max_storage_buffer_range", d.max_storage_buffer_range},
        {"max_image_dimension_2d", d.max_image_dimension_2d},
        {"max_texel_buffer_elements", d.max_texel_buffer_elements},
        {"max_push_constants_size", d.max_push_constants_size}}},
      {"shader_float64", d.shader_float64},
      {"usable", d.usable},
      {"rejected_because", d.rejected_because},
  };
}

nlohmann::json angles_json(const AngleStats& a) {
  return {{"mean_deg", a.mean_deg}, {"p99_deg", a.p99_deg}, {"max_deg", a.max_deg}, {"texels", a.count}};
}

}  // namespace

std::string report_json(const BakeResult& r) {
  nlohmann::json j;
  j["kiln_version"] = r.kiln_version;
  j["status"] = "ok";
  j["command"] = r.command_line;
  j["device"] = device_json(r.device);
  if (r.pipelines_created > 0)
    j["pipelines"] = {{"created", r.pipelines_created}, {"seconds", r.pipeline_seconds}};
  j["devices_considered"] = nlohmann::json::array();
  for (const DeviceInfo& d : r.devices_considered) j["devices_considered"].push_back(device_json(d));
  j["inputs"] = nlohmann::json::array();
  for (const InputReport& in : r.inputs)
    j["inputs"].push_back({{"role", in.role},
                           {"path", in.path},
                           {"hash", in.hash},
                           {"width", in.width},
                           {"height", in.height},
                           {"channels", in.channels},
                           {"pixel_type", in.pixel_type},
                           {"channel_used", in.channel_used}});
  j["options"] = r.options_json.empty() ? nlohmann::json::object() : nlohmann::json::parse(r.options_json);
  j["stages"] = nlohmann::json::array();
  for (const StageReport& s : r.stages) {
    nlohmann::json stage = {{"name", s.name}, {"ran", s.ran}, {"reason", s.reason}, {"seconds", s.seconds}};
    if (s.device_seconds >= 0) stage["device_seconds"] = s.device_seconds;
    j["stages"].push_back(stage);
  }
  j["outputs"] = nlohmann::json::array();
  for (const OutputReport& o : r.outputs) {
    if (o.role == "mesh") {
      j["outputs"].push_back({{"role", o.role}, {"path", o.path}, {"bytes", o.bytes}});
      continue;
    }
    if (o.role == "frames") {
      j["outputs"].push_back({{"role", o.role}, {"path", o.path}, {"width", o.width}, {"height", o.height},
                              {"channels", o.channels}, {"pixel_type", o.pixel_type},
                              {"compression", o.compression}, {"bytes", o.bytes}});
      continue;
    }
    if (o.role == "solid" || o.role == "volume") {  // solid textures (src/solid.cpp)
      nlohmann::json out = {{"role", o.role},         {"path", o.path},         {"width", o.width},
                            {"height", o.height},     {"channels", o.channels}, {"pixel_type", o.pixel_type},
                            {"compression", o.compression}, {"bytes", o.bytes}, {"pattern", o.pattern}};
      if (o.role == "solid") out["covered_texels"] = o.covered_texels;
      if (o.solid_error)
        out["error"] = {{"against", "kiln's double-precision CPU evaluation"},
                        {"max_abs", o.solid_error->max_abs},
                        {"mean_abs", o.solid_error->mean_abs},
                        {"values", o.solid_error->count},
                        {"stored", o.solid_error->stored},
                        {"file_max_abs", o.solid_error->file_max_abs},
                        {"file_mean_abs", o.solid_error->file_mean_abs}};
      j["outputs"].push_back(out);
      continue;
    }
    nlohmann::json error = {{"file_loss", angles_json(o.file_loss)}};
    if (o.discretization) error["discretization"] = angles_json(*o.discretization);
    if (o.analytic_error) error["analytic"] = angles_json(*o.analytic_error);
    nlohmann::json out = {{"role", o.role},
                          {"path", o.path},
                          {"width", o.width},
                          {"height", o.height},
                          {"channels", o.channels},
                          {"pixel_type", o.pixel_type},
                          {"compression", o.compression},
                          {"bytes", o.bytes},
                          {"error", error}};
    if (o.discretization) {
      out["covered_texels"] = o.covered_texels;
      out["singular_texels"] = o.singular_texels;
    }
    j["outputs"].push_back(out);
  }
  if (r.mesh)
    j["mesh"] = {{"primitives", r.mesh->primitives},
                 {"triangles", r.mesh->triangles},
                 {"primitives_with_valid_tangents", r.mesh->primitives_with_valid_tangents},
                 {"primitives_generated", r.mesh->primitives_generated},
                 {"primitives_flat", r.mesh->primitives_flat},
                 {"degenerate_triangles", r.mesh->degenerate_triangles}};
  j["tiles"] = r.tiles;
  j["bands"] = r.bands;
  j["validation_messages"] = r.validation_messages;
  j["seconds"] = r.seconds;
  // Build pipelines (docs/pipeline.md): each output's kiln:record, every file read, the incremental check.
  for (std::size_t i = 0; i < r.outputs.size(); ++i)
    if (!r.outputs[i].record.empty()) j["outputs"][i]["record"] = nlohmann::json::parse(r.outputs[i].record);
  j["files_read"] = r.files_read;
  j["up_to_date"] = r.up_to_date;
  if (!r.incremental_reason.empty()) j["incremental"] = r.incremental_reason;
  return j.dump(2) + "\n";
}

std::string devices_json(const std::vector<DeviceInfo>& devices) {
  nlohmann::json j = nlohmann::json::array();
  for (const DeviceInfo& d : devices) j.push_back(device_json(d));
  return nlohmann::json{{"devices", j}}.dump(2) + "\n";
}

std::string error_report_json(const Error& e, const std::string& command_line) {
  nlohmann::json j = {{"status", "error"},
                      {"command", command_line},
                      {"error", {{"kind", to_string(e.code)}, {"file", e.file}, {"message", e.message}}}};
  return j.dump(2) + "\n";
}

}  // namespace kiln
