#include "io/references.h"

#include "io/json_io.h"
#include "libblend/core/errors.h"

namespace blend::io {

std::vector<Reference> read_references(const std::filesystem::path& path) {
  const nlohmann::json j = read_json(path);
  const nlohmann::json* list = &j;
  if (j.is_object()) {
    if (!j.contains("references"))
      throw IoError(path.string() + ": expected an object with a \"references\" array");
    list = &j["references"];
  }
  if (!list->is_array()) throw IoError(path.string() + ": \"references\" must be an array");
  std::vector<Reference> refs;
  for (size_t i = 0; i < list->size(); ++i) {
    const auto& e = (*list)[i];
    const std::string who = path.string() + ": reference " + std::to_string(i) + ": ";
    if (!e.is_object() || !e.contains("patch") || !e["patch"].is_number_integer())
      throw IoError(who + "needs an integer \"patch\" vertex index");
    Reference r;
    r.patch_vertex = e["patch"].get<int>();
    if (e.contains("base")) {
      if (!e["base"].is_number_integer()) throw IoError(who + "\"base\" must be an integer");
      r.base_vertex = e["base"].get<int>();
    } else if (e.contains("base_face")) {
      if (!e["base_face"].is_number_integer() || !e.contains("bary") || !e["bary"].is_array() ||
          e["bary"].size() != 3)
        throw IoError(who + "\"base_face\" needs an integer face and a 3-element \"bary\"");
      r.base_face = e["base_face"].get<int>();
      for (int k = 0; k < 3; ++k) {
        if (!e["bary"][k].is_number()) throw IoError(who + "\"bary\" entries must be numbers");
        r.bary[k] = e["bary"][k].get<double>();
      }
    } else {
      throw IoError(who + "needs \"base\" (vertex) or \"base_face\" + \"bary\"");
    }
    refs.push_back(r);
  }
  return refs;
}

void write_references(const std::filesystem::path& path, const std::vector<Reference>& refs) {
  nlohmann::json list = nlohmann::json::array();
  for (const auto& r : refs) {
    if (r.base_vertex >= 0)
      list.push_back({{"patch", r.patch_vertex}, {"base", r.base_vertex}});
    else
      list.push_back({{"patch", r.patch_vertex},
                      {"base_face", r.base_face},
                      {"bary", {r.bary[0], r.bary[1], r.bary[2]}}});
  }
  write_json(path, {{"references", list}});
}

}  // namespace blend::io
