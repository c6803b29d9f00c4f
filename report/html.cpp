#include "report/html.h"

#include <openssl/evp.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <set>
#include <sstream>

#include "io/atomic_file.h"
#include "libblend/core/errors.h"
#include "report/preview.h"

namespace blend::report {

namespace {

using json = nlohmann::json;

std::string base64(const void* data, std::size_t bytes) {
  std::string out(4 * ((bytes + 2) / 3) + 1, '\0');
  const int n = EVP_EncodeBlock(reinterpret_cast<unsigned char*>(out.data()),
                                static_cast<const unsigned char*>(data), int(bytes));
  out.resize(std::size_t(n));
  return out;
}

std::string read_text(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in)
    throw IoError("html report: cannot read " + path.string() +
                  " (three.js: install Debian's libjs-three)");
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string escape(const std::string& text) {
  std::string out;
  for (char c : text) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      default: out += c;
    }
  }
  return out;
}

/// JSON text that is safe inside <script>: no "</" sequence.
std::string script_json(const json& j) {
  std::string s = j.dump(-1, ' ', false, json::error_handler_t::replace);
  std::string out;
  out.reserve(s.size());
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s[i] == '<' && i + 1 < s.size() && s[i + 1] == '/') {
      out += "<\\/";
      ++i;
    } else {
      out += s[i];
    }
  }
  return out;
}

std::string cell_text(const json& v) {
  if (v.is_null()) return "-";
  if (v.is_number_float()) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.6g", v.get<double>());
    return buf;
  }
  if (v.is_string()) return v.get<std::string>();
  return v.dump();
}

std::string table_html(const HtmlTable& t, const json& report) {
  std::ostringstream h;
  h << "<h2>" << escape(t.title) << "</h2><table class=\"numbers\">";
  if (t.columns.size() > 1) {
    h << "<tr><th></th>";
    for (const auto& c : t.columns) h << "<th>" << escape(c) << "</th>";
    h << "</tr>";
  }
  for (const auto& row : t.rows) {
    h << "<tr><th>" << escape(row.label) << "</th>";
    for (const auto& p : row.pointers) {
      json v = nullptr;
      try {
        const json::json_pointer ptr(p);
        if (report.contains(ptr)) v = report.at(ptr);
      } catch (const json::exception&) {
        throw InvalidInput("html report: bad JSON pointer '" + p + "'");
      }
      h << "<td data-pointer=\"" << escape(p) << "\" data-value=\"" << escape(v.dump()) << "\">"
        << escape(cell_text(v)) << "</td>";
    }
    h << "</tr>";
  }
  h << "</table>";
  return h.str();
}

std::string legend_css(const std::string& colormap) {
  std::string s = "linear-gradient(to right";
  for (int k = 0; k <= 8; ++k) {
    const io::Rgb c = io::colormap(colormap, k / 8.0);
    char buf[48];
    std::snprintf(buf, sizeof buf, ", rgb(%d,%d,%d)", c.r, c.g, c.b);
    s += buf;
  }
  return s + ")";
}

constexpr const char* kStyle = R"CSS(
body { margin: 0; font: 14px DejaVu Sans, Helvetica, Arial, sans-serif; color: #222; display: flex; height: 100vh; }
#side { width: 340px; overflow-y: auto; padding: 12px 16px; box-sizing: border-box; border-right: 1px solid #ddd; background: #fafafa; }
#side h1 { font-size: 18px; margin: 0 0 4px; } #side h2 { font-size: 15px; margin: 16px 0 6px; }
#side .sub { color: #666; font-size: 12px; margin-bottom: 8px; }
#views { flex: 1; position: relative; }
#views canvas { position: absolute; left: 0; top: 0; width: 100%; height: 100%; }
.vtitle { position: absolute; top: 6px; font-weight: bold; background: rgba(255,255,255,0.8); padding: 2px 6px; pointer-events: none; }
label.layer { display: block; margin: 3px 0; }
.legend { margin: 6px 0 10px; font-size: 12px; } .legend .bar { height: 12px; border: 1px solid #aaa; }
.legend .ends { display: flex; justify-content: space-between; }
table.numbers { border-collapse: collapse; font-size: 12px; width: 100%; }
table.numbers th, table.numbers td { border-bottom: 1px solid #e4e4e4; padding: 2px 4px; text-align: left; }
table.numbers td { text-align: right; font-family: DejaVu Sans Mono, monospace; }
.note { font-size: 11px; color: #777; }
#blend-errors { color: #b00; white-space: pre-wrap; font-size: 11px; }
#blend-errors:empty { display: none; }
)CSS";

// Collects script errors before anything else runs (the browser test reads them).
constexpr const char* kErrorScript = R"JS(
window.blendErrors = [];
window.addEventListener('error', function (e) { window.blendErrors.push(String(e.message || e)); showErrors(); });
(function () { var ce = console.error; console.error = function () { window.blendErrors.push(Array.prototype.join.call(arguments, ' ')); showErrors(); ce.apply(console, arguments); }; })();
function showErrors() { var p = document.getElementById('blend-errors'); if (p) p.textContent = window.blendErrors.join('\n'); document.body.setAttribute('data-errors', String(window.blendErrors.length)); }
)JS";

constexpr const char* kAppScript = R"JS(
(function () {
  var data = JSON.parse(document.getElementById('blend-data').textContent);
  function bytes(s) { var b = atob(s), u = new Uint8Array(b.length); for (var i = 0; i < b.length; ++i) u[i] = b.charCodeAt(i); return u; }
  var hidden = {}, shown = {};
  (location.hash.slice(1).split('&')).forEach(function (kv) {
    var p = kv.split('='); if (p.length != 2) return;
    p[1].split(',').forEach(function (id) { if (p[0] == 'hide') hidden[id] = 1; if (p[0] == 'show') shown[id] = 1; });
  });
  var geometry = {}, box = new THREE.Box3();
  data.layers.forEach(function (L) {
    var g = new THREE.BufferGeometry();
    g.setAttribute('position', new THREE.BufferAttribute(new Float32Array(bytes(L.positions).buffer), 3));
    g.setIndex(new THREE.BufferAttribute(new Uint32Array(bytes(L.indices).buffer), 1));
    if (L.colors) g.setAttribute('color', new THREE.BufferAttribute(bytes(L.colors), 3, true));
    g.computeVertexNormals();
    g.computeBoundingBox();
    box.union(g.boundingBox);
    geometry[L.id] = g;
    L.visible = (L.visible && !hidden[L.id]) || !!shown[L.id];
  });
  var container = document.getElementById('views');
  var renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
  renderer.setPixelRatio(window.devicePixelRatio || 1);
  renderer.setClearColor(0xffffff, 1);
  container.appendChild(renderer.domElement);
  var views = data.views.length ? data.views : [{ title: '', layers: data.layers.map(function (L) { return L.id; }) }];
  var meshes = {};
  var scenes = views.map(function (v, k) {
    var scene = new THREE.Scene();
    scene.add(new THREE.HemisphereLight(0xffffff, 0x606070, 0.55));
    v.layers.forEach(function (id) {
      var L = data.layers.filter(function (x) { return x.id == id; })[0];
      var m = new THREE.MeshPhongMaterial({ color: L.colors ? 0xffffff : new THREE.Color(L.color[0] / 255, L.color[1] / 255, L.color[2] / 255),
        vertexColors: L.colors ? THREE.VertexColors : THREE.NoColors, side: THREE.DoubleSide, shininess: 12, specular: 0x222222,
        polygonOffset: !!L.behind, polygonOffsetFactor: L.behind ? 2 : 0, polygonOffsetUnits: L.behind ? 2 : 0 });
      var mesh = new THREE.Mesh(geometry[id], m);
      mesh.visible = L.visible;
      scene.add(mesh);
      (meshes[id] = meshes[id] || []).push(mesh);
    });
    var t = document.createElement('div');
    t.className = 'vtitle'; t.textContent = v.title;
    t.style.left = (100 * k / views.length + 0.5) + '%';
    container.appendChild(t);
    return scene;
  });
  var sphere = new THREE.Sphere(); box.getBoundingSphere(sphere);
  var target = data.camera ? new THREE.Vector3().fromArray(data.camera.target) : sphere.center;
  var radius = data.camera ? data.camera.radius : sphere.radius;
  var dir = data.camera ? new THREE.Vector3().fromArray(data.camera.direction).normalize() : new THREE.Vector3(0.55, -0.65, 0.52).normalize();
  var camera = new THREE.PerspectiveCamera(30, 1, radius / 100, radius * 100);
  // Far enough that `radius` about fills the narrower side of a view.
  var aspect0 = Math.max(0.05, (container.clientWidth / views.length) / Math.max(1, container.clientHeight));
  var distance = 0.8 * radius / Math.tan(15 * Math.PI / 180) / Math.min(1, aspect0);
  camera.position.copy(target).addScaledVector(dir, distance);
  camera.up.set(0, 0, 1);
  if (Math.abs(dir.z) > 0.95) camera.up.set(0, 1, 0);
  var light = new THREE.DirectionalLight(0xffffff, 0.6);
  light.position.set(0.3, 0.6, 1);
  camera.add(light);
  var controls = new THREE.OrbitControls(camera, renderer.domElement);
  controls.target.copy(target);
  controls.update();
  function render() {
    var w = container.clientWidth, h = container.clientHeight, n = scenes.length;
    renderer.setSize(w, h, false);
    renderer.setScissorTest(true);
    camera.aspect = (w / n) / h; camera.updateProjectionMatrix();
    scenes.forEach(function (s, k) {
      var x = Math.floor(k * w / n), vw = Math.floor((k + 1) * w / n) - x;
      renderer.setViewport(x, 0, vw, h); renderer.setScissor(x, 0, vw, h);
      s.add(camera);
      renderer.render(s, camera);
    });
  }
  controls.addEventListener('change', render);
  window.addEventListener('resize', render);
  var list = document.getElementById('layers');
  data.layers.forEach(function (L) {
    var label = document.createElement('label'); label.className = 'layer';
    var box = document.createElement('input'); box.type = 'checkbox'; box.checked = L.visible; box.id = 'layer-' + L.id;
    box.addEventListener('change', function () { (meshes[L.id] || []).forEach(function (m) { m.visible = box.checked; }); render(); });
    label.appendChild(box); label.appendChild(document.createTextNode(' ' + L.name + (L.note ? ' (' + L.note + ')' : '')));
    list.appendChild(label);
  });
  window.blendToggle = function (id, on) { var b = document.getElementById('layer-' + id); b.checked = on; b.dispatchEvent(new Event('change')); };
  render();
  document.body.setAttribute('data-ready', '1');
  showErrors();
})();
)JS";

}  // namespace

std::filesystem::path default_three_dir() {
  if (const char* env = std::getenv("BLEND_THREE_DIR"); env && *env) return env;
  return BLEND_THREE_DIR;
}

std::vector<io::Rgb> scalar_colors(const std::vector<double>& values, const std::string& colormap,
                                   double& min, double& max) {
  if (std::isnan(min) || std::isnan(max)) {
    double lo = INFINITY, hi = -INFINITY;
    for (double v : values)
      if (std::isfinite(v)) lo = std::min(lo, v), hi = std::max(hi, v);
    if (!std::isfinite(lo)) lo = 0, hi = 1;
    if (std::isnan(min)) min = lo;
    if (std::isnan(max)) max = hi;
  }
  const double span = max > min ? max - min : 1.0;
  std::vector<io::Rgb> out;
  out.reserve(values.size());
  for (double v : values)
    out.push_back(std::isfinite(v) ? io::colormap(colormap, std::clamp((v - min) / span, 0.0, 1.0))
                                   : io::Rgb{175, 180, 195});
  return out;
}

HtmlResult write_html(const HtmlPage& page, const std::filesystem::path& path,
                      const HtmlOptions& options) {
  if (page.layers.empty()) throw InvalidInput("html report: no layer to show");
  std::set<std::string> ids;
  for (const auto& L : page.layers) {
    if (L.mesh == nullptr) throw InvalidInput("html report: layer '" + L.id + "' has no mesh");
    if (!ids.insert(L.id).second) throw InvalidInput("html report: layer id '" + L.id + "' repeats");
  }
  for (const auto& v : page.views)
    for (const auto& id : v.layers)
      if (!ids.count(id)) throw InvalidInput("html report: view '" + v.title + "' names no layer '" + id + "'");
  const std::string three = read_text(options.three_dir / "three.min.js");
  const std::string orbit = read_text(options.three_dir / "examples" / "js" / "controls" / "OrbitControls.js");

  std::ostringstream side;
  side << "<h1>" << escape(page.title) << "</h1><div class=\"sub\">" << escape(page.subtitle)
       << "</div><h2>Layers</h2><div id=\"layers\"></div>";
  std::set<std::string> legends;  // layers on one scale share one legend
  for (const auto& L : page.layers)
    if (!L.colormap.empty() &&
        legends.insert(L.colormap + "|" + std::to_string(L.scalar_min) + "|" +
                       std::to_string(L.scalar_max) + "|" + L.scalar_label)
            .second) {
      char lo[32], hi[32];
      std::snprintf(lo, sizeof lo, "%.4g", L.scalar_min);
      std::snprintf(hi, sizeof hi, "%.4g", L.scalar_max);
      side << "<div class=\"legend\" data-layer=\"" << escape(L.id) << "\">" << escape(L.name) << ": "
           << escape(L.scalar_label) << "<div class=\"bar\" style=\"background: "
           << legend_css(L.colormap) << "\"></div><div class=\"ends\"><span>" << lo
           << "</span><span>" << hi << "</span></div></div>";
    }
  for (const auto& t : page.tables) side << table_html(t, page.report);
  side << "<p class=\"note\">Drag to orbit, scroll to zoom, right-drag to pan.</p>"
          "<pre id=\"blend-errors\"></pre>";

  int budget = options.max_faces_per_layer;
  for (int attempt = 0; attempt < 12; ++attempt) {
    json data;
    data["title"] = page.title;
    data["layers"] = json::array();
    int decimated = 0;
    for (const auto& L : page.layers) {
      if (!L.vertex_colors.empty() && L.vertex_colors.size() != L.mesh->n_vertices())
        throw InvalidInput("html report: layer '" + L.id + "' has " +
                           std::to_string(L.vertex_colors.size()) + " colours for " +
                           std::to_string(L.mesh->n_vertices()) + " vertices");
      const PreviewMesh p =
          make_preview(*L.mesh, L.vertex_colors.empty() ? nullptr : &L.vertex_colors, budget);
      decimated += p.decimated ? 1 : 0;
      json l = {{"id", L.id},
                {"name", L.name},
                {"visible", L.visible},
                {"behind", L.behind},
                {"color", {L.color.r, L.color.g, L.color.b}},
                {"positions", base64(p.positions.data(), p.positions.size() * sizeof(float))},
                {"indices", base64(p.indices.data(), p.indices.size() * sizeof(std::uint32_t))},
                {"vertices", p.source_vertices},
                {"faces", p.source_faces}};
      l["colors"] = p.colors.empty() ? json(nullptr) : json(base64(p.colors.data(), p.colors.size()));
      if (p.decimated)
        l["note"] = "preview: " + std::to_string(p.faces()) + " of " +
                    std::to_string(p.source_faces) + " triangles";
      data["layers"].push_back(std::move(l));
    }
    data["views"] = json::array();
    for (const auto& v : page.views) data["views"].push_back({{"title", v.title}, {"layers", v.layers}});
    if (page.target && page.direction && page.radius > 0)
      data["camera"] = {{"target", {page.target->x(), page.target->y(), page.target->z()}},
                        {"direction", {page.direction->x(), page.direction->y(), page.direction->z()}},
                        {"radius", page.radius}};
    std::ostringstream h;
    h << "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>" << escape(page.title)
      << "</title><style>" << kStyle << "</style><script>" << kErrorScript
      << "</script></head>\n<body><div id=\"side\">" << side.str()
      << "</div><div id=\"views\"></div>\n<script id=\"blend-report\" type=\"application/json\">"
      << script_json(page.report) << "</script>\n<script id=\"blend-data\" type=\"application/json\">"
      << script_json(data) << "</script>\n<script>" << three << "</script>\n<script>" << orbit
      << "</script>\n<script>" << kAppScript << "</script></body></html>\n";
    const std::string text = h.str();
    if (static_cast<long long>(text.size()) <= options.max_bytes || budget <= 1000) {
      if (static_cast<long long>(text.size()) > options.max_bytes)
        throw IoError("html report: " + path.string() + " would be " +
                      std::to_string(text.size()) + " bytes, above the cap of " +
                      std::to_string(options.max_bytes));
      io::write_text_atomic(path, text);
      return {static_cast<long long>(text.size()), decimated, budget};
    }
    // Shrink the triangle budget by the overshoot (with a margin) and retry.
    const double ratio = double(options.max_bytes) / double(text.size());
    budget = std::max(1000, int(budget * ratio * 0.9));
  }
  throw IoError("html report: " + path.string() + " does not fit " +
                std::to_string(options.max_bytes) + " bytes");
}

}  // namespace blend::report
