// Scene files: JSON, schema in docs/scene-format.md. Every key is checked for name, type and
// range; an error names the file, the key path and the problem.
#include "swsph/scene.hpp"

#include <png.h>
#include <sys/stat.h>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "swsph/error.hpp"

namespace swsph {

using nlohmann::json;

namespace {

// Scene numbers are SI (metres, m/s): magnitudes above this are refused, so that every product of
// coordinates the setup forms stays well inside float range.
constexpr double kMaxSceneMagnitude = 1e6;
// Smallest accepted positive length (depths, radii): squares stay normal floats.
constexpr double kMinSceneLength = 1e-6;

struct Reader {
  std::string origin;  // file name for messages

  [[noreturn]] void fail(const std::string& key, const std::string& what) const {
    throw Error(origin + ": " + key + ": " + what);
  }

  void keys(const json& j, const std::string& path, const std::set<std::string>& allowed) const {
    if (!j.is_object()) fail(path, "expected an object");
    for (auto it = j.begin(); it != j.end(); ++it) {
      if (!allowed.count(it.key())) {
        std::string list;
        for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
        fail(path.empty() ? it.key() : path + "." + it.key(),
             "unknown key (allowed here: " + list + ")");
      }
    }
  }

  const json& need(const json& j, const std::string& path, const std::string& key) const {
    if (!j.contains(key)) fail(path.empty() ? key : path + "." + key, "missing");
    return j.at(key);
  }

  float number(const json& j, const std::string& path) const {
    if (!j.is_number()) fail(path, std::string("expected a number, got ") + j.type_name());
    const double v = j.get<double>();
    if (!std::isfinite(v)) fail(path, "not a finite number");
    if (std::fabs(v) > kMaxSceneMagnitude) {
      std::ostringstream s;
      s << v << " is larger in magnitude than " << kMaxSceneMagnitude
        << " (scene values are in metres and m/s)";
      fail(path, s.str());
    }
    return float(v);
  }
  float number_in(const json& j, const std::string& path, double lo, double hi) const {
    const float v = number(j, path);
    if (v < lo || v > hi) {
      std::ostringstream s;
      s << v << " is out of range [" << lo << ", " << hi << "]";
      fail(path, s.str());
    }
    return v;
  }
  float positive(const json& j, const std::string& path) const {
    const float v = number(j, path);
    if (!(v >= float(kMinSceneLength))) {  // float(1e-6) < 1e-6: 1e-6 itself is accepted
      std::ostringstream s;
      s << "must be positive (at least " << kMinSceneLength << "), got " << j.dump();
      fail(path, s.str());
    }
    return v;
  }
  int integer(const json& j, const std::string& path, int lo, int hi) const {
    if (!j.is_number_integer()) fail(path, std::string("expected an integer, got ") + j.type_name());
    // compared as a double: an unsigned value above the range of long long must not wrap
    const double v = j.get<double>();
    if (v < lo || v > hi)
      fail(path, j.dump() + " is out of range [" + std::to_string(lo) + ", " +
                     std::to_string(hi) + "]");
    return int(j.get<long long>());
  }
  bool boolean(const json& j, const std::string& path) const {
    if (!j.is_boolean()) fail(path, std::string("expected true or false, got ") + j.type_name());
    return j.get<bool>();
  }
  std::string string(const json& j, const std::string& path) const {
    if (!j.is_string()) fail(path, std::string("expected a string, got ") + j.type_name());
    return j.get<std::string>();
  }
  template <size_t N>
  std::array<float, N> vec(const json& j, const std::string& path) const {
    if (!j.is_array() || j.size() != N)
      fail(path, "expected an array of " + std::to_string(N) + " numbers");
    std::array<float, N> a{};
    for (size_t k = 0; k < N; ++k) a[k] = number(j[k], path + "[" + std::to_string(k) + "]");
    return a;
  }
};

}  // namespace

Body make_body(Body::Shape shape, const float half_extents[3], const float position[3], float yaw,
               const float velocity[3], float yaw_rate) {
  Body b;
  b.shape = shape;
  for (int k = 0; k < 3; ++k) {
    b.half_extents[k] = half_extents[k];
    b.position[k] = position[k];
    b.velocity[k] = velocity[k];
  }
  b.yaw = yaw;
  b.yaw_rate = yaw_rate;
  return b;
}

namespace {

// A FIFO or a device would block or never end; a directory reads as empty.
void require_regular_file(const std::string& path, const std::string& what) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) return;  // the open that follows reports it
  if (S_ISDIR(st.st_mode)) throw Error(what + "'" + path + "' is a directory, not a file");
  if (!S_ISREG(st.st_mode)) throw Error(what + "'" + path + "' is not a regular file");
}

std::string read_file(const std::string& path) {
  require_regular_file(path, "");
  std::ifstream f(path, std::ios::binary);
  if (!f) throw Error(path + ": cannot open the file");
  std::ostringstream s;
  s << f.rdbuf();
  return s.str();
}

std::string resolve(const std::string& origin, const std::string& file) {
  if (file.empty() || file[0] == '/') return file;
  const auto slash = origin.find_last_of('/');
  return slash == std::string::npos ? file : origin.substr(0, slash + 1) + file;
}

// 16-bit (or 8-bit) grey PNG: rows are z, columns x; values scaled to [0, 1].
void load_png(const std::string& path, TerrainDesc& t, const Reader& r) {
  require_regular_file(path, r.origin + ": terrain.file: height map ");
  FILE* fp = std::fopen(path.c_str(), "rb");
  if (!fp) r.fail("terrain.file", "cannot open height map '" + path + "'");
  png_byte sig[8];
  if (std::fread(sig, 1, 8, fp) != 8 || png_sig_cmp(sig, 0, 8)) {
    std::fclose(fp);
    r.fail("terrain.file", "'" + path + "' is not a PNG file");
  }
  png_structp png = png_create_read_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png_create_info_struct(png);
  std::vector<png_bytep> rows;
  std::vector<unsigned char> data;
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_read_struct(&png, &info, nullptr);
    std::fclose(fp);
    r.fail("terrain.file", "'" + path + "' is a broken PNG file");
  }
  png_init_io(png, fp);
  png_set_sig_bytes(png, 8);
  png_read_info(png, info);
  const png_uint_32 w = png_get_image_width(png, info), h = png_get_image_height(png, info);
  const int depth = png_get_bit_depth(png, info), type = png_get_color_type(png, info);
  if (type != PNG_COLOR_TYPE_GRAY || (depth != 16 && depth != 8)) {
    png_destroy_read_struct(&png, &info, nullptr);
    std::fclose(fp);
    r.fail("terrain.file", "'" + path + "' must be a grey PNG of 8 or 16 bits");
  }
  if (w < 2 || h < 2 || w > 16384 || h > 16384) {
    png_destroy_read_struct(&png, &info, nullptr);
    std::fclose(fp);
    r.fail("terrain.file", "'" + path + "' must be between 2x2 and 16384x16384 pixels");
  }
  const size_t stride = png_get_rowbytes(png, info);
  data.resize(stride * h);
  rows.resize(h);
  for (png_uint_32 y = 0; y < h; ++y) rows[y] = data.data() + y * stride;
  png_read_image(png, rows.data());
  png_destroy_read_struct(&png, &info, nullptr);
  std::fclose(fp);
  t.nx = int(w);
  t.nz = int(h);
  t.heights.resize(size_t(w) * h);
  for (png_uint_32 y = 0; y < h; ++y)
    for (png_uint_32 x = 0; x < w; ++x) {
      float v;
      if (depth == 16)
        v = float((rows[y][2 * x] << 8) | rows[y][2 * x + 1]) / 65535.0f;
      else
        v = float(rows[y][x]) / 255.0f;
      t.heights[size_t(y) * w + x] = v;
    }
}

// CSV grid: one row of comma-separated heights per z sample.
void load_csv(const std::string& path, TerrainDesc& t, const Reader& r) {
  require_regular_file(path, r.origin + ": terrain.file: height map ");
  std::ifstream f(path);
  if (!f) r.fail("terrain.file", "cannot open height map '" + path + "'");
  std::string line;
  int rows = 0, cols = -1;
  std::vector<float> v;
  while (std::getline(f, line)) {
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    std::stringstream ss(line);
    std::string cell;
    int c = 0;
    while (std::getline(ss, cell, ',')) {
      char* end = nullptr;
      const double x = std::strtod(cell.c_str(), &end);
      while (end && (*end == ' ' || *end == '\t' || *end == '\r')) ++end;
      if (end == cell.c_str() || (end && *end) || !std::isfinite(x))
        r.fail("terrain.file", "'" + path + "' row " + std::to_string(rows + 1) + ", column " +
                                   std::to_string(c + 1) + ": '" + cell + "' is not a finite number");
      v.push_back(float(x));
      ++c;
    }
    if (cols >= 0 && c != cols)
      r.fail("terrain.file", "'" + path + "' row " + std::to_string(rows + 1) + " has " +
                                 std::to_string(c) + " values, the first row " +
                                 std::to_string(cols));
    cols = c;
    ++rows;
  }
  if (rows < 2 || cols < 2) r.fail("terrain.file", "'" + path + "' needs at least 2x2 values");
  t.nx = cols;
  t.nz = rows;
  t.heights = v;
}

void parse_terrain(const json& j, TerrainDesc& t, const Reader& r) {
  const std::string type = r.string(r.need(j, "terrain", "type"), "terrain.type");
  if (type == "flat") {
    r.keys(j, "terrain", {"type", "height"});
    t.type = TerrainDesc::Type::Flat;
  } else if (type == "slope") {
    r.keys(j, "terrain", {"type", "height", "slope"});
    t.type = TerrainDesc::Type::Slope;
    const auto s = r.vec<2>(r.need(j, "terrain", "slope"), "terrain.slope");
    t.slope_x = s[0];
    t.slope_z = s[1];
  } else if (type == "bumps") {
    r.keys(j, "terrain", {"type", "height", "slope", "bumps"});
    t.type = TerrainDesc::Type::Bumps;
    if (j.contains("slope")) {
      const auto s = r.vec<2>(j["slope"], "terrain.slope");
      t.slope_x = s[0];
      t.slope_z = s[1];
    }
    const json& b = r.need(j, "terrain", "bumps");
    if (!b.is_array()) r.fail("terrain.bumps", "expected an array");
    for (size_t k = 0; k < b.size(); ++k) {
      const std::string p = "terrain.bumps[" + std::to_string(k) + "]";
      r.keys(b[k], p, {"center", "radius", "height"});
      const auto c = r.vec<2>(r.need(b[k], p, "center"), p + ".center");
      t.bumps.push_back({c[0], c[1], r.positive(r.need(b[k], p, "radius"), p + ".radius"),
                         r.number(r.need(b[k], p, "height"), p + ".height")});
    }
  } else if (type == "heightmap") {
    r.keys(j, "terrain", {"type", "height", "file", "min", "max", "height_scale"});
    t.type = TerrainDesc::Type::HeightMap;
    t.file = resolve(r.origin, r.string(r.need(j, "terrain", "file"), "terrain.file"));
    const auto mn = r.vec<2>(r.need(j, "terrain", "min"), "terrain.min");
    const auto mx = r.vec<2>(r.need(j, "terrain", "max"), "terrain.max");
    if (!(mx[0] - mn[0] >= 1e-3f && mx[1] - mn[1] >= 1e-3f))
      r.fail("terrain.max", "must exceed terrain.min by at least 1 mm on both axes");
    t.map_min_x = mn[0];
    t.map_min_z = mn[1];
    t.map_max_x = mx[0];
    t.map_max_z = mx[1];
    if (j.contains("height_scale")) t.height_scale = r.number(j["height_scale"], "terrain.height_scale");
    const bool csv = t.file.size() >= 4 && t.file.compare(t.file.size() - 4, 4, ".csv") == 0;
    if (csv)
      load_csv(t.file, t, r);
    else
      load_png(t.file, t, r);
  } else {
    r.fail("terrain.type", "'" + type + "' is not one of flat, slope, bumps, heightmap");
  }
  if (j.contains("height")) t.height = r.number(j["height"], "terrain.height");
  for (float& v : t.heights) {
    v = t.height + t.height_scale * v;
    if (!(std::fabs(v) <= kMaxSceneMagnitude)) {
      std::ostringstream m;
      m << "'" << t.file << "' holds a height of " << v
        << " (after height and height_scale), larger in magnitude than " << kMaxSceneMagnitude;
      r.fail("terrain.file", m.str());
    }
  }
}

}  // namespace

float terrain_height(const TerrainDesc& t, float x, float z) {
  if (t.type == TerrainDesc::Type::HeightMap) {
    const float dx = (t.map_max_x - t.map_min_x) / float(t.nx - 1);
    const float dz = (t.map_max_z - t.map_min_z) / float(t.nz - 1);
    // clamped so that a NaN position reads the map's corner, never outside it
    auto clamp_index = [](float f, int n) { return f >= 0.0f ? std::min(f, float(n - 1)) : 0.0f; };
    const float fx = clamp_index((x - t.map_min_x) / dx, t.nx);
    const float fz = clamp_index((z - t.map_min_z) / dz, t.nz);
    const int i = std::min(int(fx), t.nx - 2), j = std::min(int(fz), t.nz - 2);
    const float tx = fx - float(i), tz = fz - float(j);
    auto H = [&](int a, int b) { return t.heights[size_t(b) * size_t(t.nx) + size_t(a)]; };
    return (1 - tz) * ((1 - tx) * H(i, j) + tx * H(i + 1, j)) +
           tz * ((1 - tx) * H(i, j + 1) + tx * H(i + 1, j + 1));
  }
  float h = t.height + t.slope_x * x + t.slope_z * z;
  for (const Bump& b : t.bumps) {
    const float d2 = (x - b.cx) * (x - b.cx) + (z - b.cz) * (z - b.cz);
    h += b.height * std::exp(-d2 / (b.radius * b.radius));
  }
  return h;
}

Scene parse_scene(const std::string& text, const std::string& origin) {
  Reader r{origin};
  json j;
  try {
    j = json::parse(text);
  } catch (const json::parse_error& e) {
    // locate the byte offset as line:column
    size_t line = 1, col = 1;
    for (size_t k = 0; k < e.byte && k < text.size(); ++k) {
      if (text[k] == '\n') { ++line; col = 1; } else { ++col; }
    }
    std::string msg = e.what();
    const auto p = msg.find("parse error");
    throw Error(origin + ":" + std::to_string(line) + ":" + std::to_string(col) +
                ": JSON syntax error: " + (p != std::string::npos ? msg.substr(p) : msg));
  } catch (const json::exception& e) {  // e.g. a number too large for a double
    std::string msg = e.what();
    const auto p = msg.find(']');
    throw Error(origin + ": JSON error: " + (p != std::string::npos ? msg.substr(p + 2) : msg));
  }
  r.keys(j, "", {"name", "description", "domain", "terrain", "obstacles", "water_2d", "water_3d",
                 "sources_2d", "emitters", "camera", "preset", "params", "steps"});
  Scene s;
  s.path = origin;
  if (j.contains("name")) s.name = r.string(j["name"], "name");
  if (s.name.empty()) {
    auto slash = origin.find_last_of('/');
    std::string base = slash == std::string::npos ? origin : origin.substr(slash + 1);
    auto dot = base.rfind('.');
    s.name = dot == std::string::npos ? base : base.substr(0, dot);
  }
  if (j.contains("description")) s.description = r.string(j["description"], "description");
  if (j.contains("steps")) s.default_steps = r.integer(j["steps"], "steps", 1, 100000000);

  // the preset, then params: spacing and friends are needed to check the rest
  if (j.contains("preset")) {
    try {
      s.params = preset_params(r.string(j["preset"], "preset"));
    } catch (const Error& e) {
      throw Error(origin + ": preset: " + e.what());
    }
  }
  if (j.contains("params")) {
    const json& p = j["params"];
    if (!p.is_object()) r.fail("params", "expected an object");
    for (auto it = p.begin(); it != p.end(); ++it) {
      try {
        if (it->is_boolean())
          set_param_bool(s.params, it.key(), it->get<bool>());
        else if (it->is_string())
          set_param_choice(s.params, it.key(), it->get<std::string>());
        else if (it->is_number())
          set_param(s.params, it.key(), it->get<double>());
        else
          throw Error(std::string("parameter '") + it.key() + "': expected a number, string or boolean, got " + it->type_name());
      } catch (const Error& e) {
        throw Error(origin + ": params." + it.key() + ": " + e.what());
      }
    }
    // a threshold of the form not in use would be ignored: refused by name
    const bool paper = s.params.spawn_thresholds == SpawnThresholds::Paper;
    for (const char* k : {"gamma_3d", "gamma_top", "gamma_steep", "gamma_3d_ratio",
                          "gamma_top_ratio", "gamma_steep_ratio"}) {
      const bool ratio = std::string(k).find("_ratio") != std::string::npos;
      if (p.contains(k) && ratio == paper)
        r.fail(std::string("params.") + k,
               ratio ? "a threshold of the scaled spawn rule, unused with spawn_thresholds "
                       "\"paper\" (the paper's preset): use gamma_3d, gamma_top, gamma_steep"
                     : "a threshold of the paper's spawn rule (m/s, m), unused with "
                       "spawn_thresholds \"scaled\" (the default): set \"spawn_thresholds\": "
                       "\"paper\" to use it, or the dimensionless gamma_3d_ratio, "
                       "gamma_top_ratio, gamma_steep_ratio");
    }
  }

  const json& d = r.need(j, "", "domain");
  r.keys(d, "domain", {"min", "max"});
  s.domain_min = r.vec<3>(r.need(d, "domain", "min"), "domain.min");
  s.domain_max = r.vec<3>(r.need(d, "domain", "max"), "domain.max");

  if (j.contains("terrain")) parse_terrain(j["terrain"], s.terrain, r);

  if (j.contains("obstacles")) {
    const json& o = j["obstacles"];
    if (!o.is_array()) r.fail("obstacles", "expected an array");
    for (size_t k = 0; k < o.size(); ++k) {
      const std::string p = "obstacles[" + std::to_string(k) + "]";
      Obstacle ob;
      const std::string type = r.string(r.need(o[k], p, "type"), p + ".type");
      if (type == "box") {
        r.keys(o[k], p, {"type", "min", "max", "top"});
        const auto mn = r.vec<2>(r.need(o[k], p, "min"), p + ".min");
        const auto mx = r.vec<2>(r.need(o[k], p, "max"), p + ".max");
        if (!(mx[0] > mn[0] && mx[1] > mn[1])) r.fail(p + ".max", "must exceed min in x and z");
        ob.type = Obstacle::Type::Box;
        ob.min_x = mn[0]; ob.min_z = mn[1]; ob.max_x = mx[0]; ob.max_z = mx[1];
      } else if (type == "cylinder") {
        r.keys(o[k], p, {"type", "center", "radius", "top"});
        const auto c = r.vec<2>(r.need(o[k], p, "center"), p + ".center");
        ob.type = Obstacle::Type::Cylinder;
        ob.cx = c[0]; ob.cz = c[1];
        ob.radius = r.positive(r.need(o[k], p, "radius"), p + ".radius");
      } else {
        r.fail(p + ".type", "'" + type + "' is not one of box, cylinder");
      }
      ob.top = r.number(r.need(o[k], p, "top"), p + ".top");
      s.obstacles.push_back(ob);
    }
  }

  // sources and emitters: their ranges are checked when a solver is built (Solver::add_*)
  if (j.contains("sources_2d")) {
    const json& o = j["sources_2d"];
    if (!o.is_array()) r.fail("sources_2d", "expected an array");
    for (size_t k = 0; k < o.size(); ++k) {
      const std::string p = "sources_2d[" + std::to_string(k) + "]";
      r.keys(o[k], p, {"center", "radius", "rate", "enabled"});
      Source2D q;
      const auto c = r.vec<2>(r.need(o[k], p, "center"), p + ".center");
      q.center_x = c[0];
      q.center_z = c[1];
      q.radius = r.positive(r.need(o[k], p, "radius"), p + ".radius");
      q.rate = r.number(r.need(o[k], p, "rate"), p + ".rate");
      if (o[k].contains("enabled")) q.enabled = r.boolean(o[k]["enabled"], p + ".enabled");
      s.sources_2d.push_back(q);
    }
  }
  if (j.contains("emitters")) {
    const json& o = j["emitters"];
    if (!o.is_array()) r.fail("emitters", "expected an array");
    for (size_t k = 0; k < o.size(); ++k) {
      const std::string p = "emitters[" + std::to_string(k) + "]";
      r.keys(o[k], p, {"position", "direction", "speed", "radius", "enabled"});
      Emitter3D e;
      const auto pos = r.vec<3>(r.need(o[k], p, "position"), p + ".position");
      const auto dir = r.vec<3>(r.need(o[k], p, "direction"), p + ".direction");
      for (int d = 0; d < 3; ++d) {
        e.position[d] = pos[size_t(d)];
        e.direction[d] = dir[size_t(d)];
      }
      e.speed = r.positive(r.need(o[k], p, "speed"), p + ".speed");
      e.radius = r.positive(r.need(o[k], p, "radius"), p + ".radius");
      if (o[k].contains("enabled")) e.enabled = r.boolean(o[k]["enabled"], p + ".enabled");
      s.emitters.push_back(e);
    }
  }

  if (j.contains("water_2d")) {
    const json& w = j["water_2d"];
    if (!w.is_array()) r.fail("water_2d", "expected an array");
    for (size_t k = 0; k < w.size(); ++k) {
      const std::string p = "water_2d[" + std::to_string(k) + "]";
      Water2D region;
      const std::string shape = r.string(r.need(w[k], p, "shape"), p + ".shape");
      if (shape == "rectangle") {
        r.keys(w[k], p, {"shape", "min", "max", "depth", "surface", "velocity"});
        const auto mn = r.vec<2>(r.need(w[k], p, "min"), p + ".min");
        const auto mx = r.vec<2>(r.need(w[k], p, "max"), p + ".max");
        if (!(mx[0] > mn[0] && mx[1] > mn[1])) r.fail(p + ".max", "must exceed min in x and z");
        region.shape = Water2D::Shape::Rectangle;
        region.min_x = mn[0]; region.min_z = mn[1]; region.max_x = mx[0]; region.max_z = mx[1];
      } else if (shape == "disc") {
        r.keys(w[k], p, {"shape", "center", "radius", "depth", "surface", "velocity"});
        const auto c = r.vec<2>(r.need(w[k], p, "center"), p + ".center");
        region.shape = Water2D::Shape::Disc;
        region.cx = c[0]; region.cz = c[1];
        region.radius = r.positive(r.need(w[k], p, "radius"), p + ".radius");
      } else {
        r.fail(p + ".shape", "'" + shape + "' is not one of rectangle, disc");
      }
      if (w[k].contains("depth") == w[k].contains("surface"))
        r.fail(p, "give exactly one of 'depth' and 'surface'");
      if (w[k].contains("depth")) {
        region.depth = r.positive(w[k]["depth"], p + ".depth");
      } else {
        region.has_surface = true;
        region.surface = r.number(w[k]["surface"], p + ".surface");
      }
      if (w[k].contains("velocity")) {
        const auto v = r.vec<2>(w[k]["velocity"], p + ".velocity");
        region.vx = v[0]; region.vz = v[1];
      }
      s.water_2d.push_back(region);
    }
  }

  if (j.contains("water_3d")) {
    const json& w = j["water_3d"];
    if (!w.is_array()) r.fail("water_3d", "expected an array");
    for (size_t k = 0; k < w.size(); ++k) {
      const std::string p = "water_3d[" + std::to_string(k) + "]";
      Water3D body;
      const std::string shape = r.string(r.need(w[k], p, "shape"), p + ".shape");
      if (shape == "block") {
        r.keys(w[k], p, {"shape", "min", "max", "velocity"});
        body.shape = Water3D::Shape::Block;
        body.min = r.vec<3>(r.need(w[k], p, "min"), p + ".min");
        body.max = r.vec<3>(r.need(w[k], p, "max"), p + ".max");
        for (int a = 0; a < 3; ++a)
          if (!(body.max[size_t(a)] > body.min[size_t(a)])) r.fail(p + ".max", "must exceed min on every axis");
      } else if (shape == "sphere") {
        r.keys(w[k], p, {"shape", "center", "radius", "velocity"});
        body.shape = Water3D::Shape::Sphere;
        body.center = r.vec<3>(r.need(w[k], p, "center"), p + ".center");
        body.radius = r.positive(r.need(w[k], p, "radius"), p + ".radius");
      } else {
        r.fail(p + ".shape", "'" + shape + "' is not one of block, sphere");
      }
      if (w[k].contains("velocity")) body.velocity = r.vec<3>(w[k]["velocity"], p + ".velocity");
      s.water_3d.push_back(body);
    }
  }

  if (j.contains("camera")) {
    const json& c = j["camera"];
    r.keys(c, "camera", {"position", "target", "fov", "width", "height"});
    s.camera.given = true;
    s.camera.position = r.vec<3>(r.need(c, "camera", "position"), "camera.position");
    s.camera.target = r.vec<3>(r.need(c, "camera", "target"), "camera.target");
    const float dx = s.camera.target[0] - s.camera.position[0],
                dy = s.camera.target[1] - s.camera.position[1],
                dz = s.camera.target[2] - s.camera.position[2];
    if (!(dx * dx + dy * dy + dz * dz > 1e-8f))
      r.fail("camera.target", "must differ from camera.position (the view direction)");
    if (c.contains("fov")) s.camera.fov_deg = r.number_in(c["fov"], "camera.fov", 1.0, 179.0);
    if (c.contains("width")) s.camera.width = r.integer(c["width"], "camera.width", 16, 8192);
    if (c.contains("height")) s.camera.height = r.integer(c["height"], "camera.height", 16, 8192);
  }

  try {
    validate_scene(s);
  } catch (const Error& e) {
    throw Error(origin + ": " + e.what());
  }
  return s;
}

Scene load_scene(const std::string& path) { return parse_scene(read_file(path), path); }

void validate_scene(const Scene& s) {
  try {
    validate(s.params);
  } catch (const Error& e) {
    throw Error(std::string("params: ") + e.what());
  }
  for (int a = 0; a < 3; ++a)
    if (!(s.domain_max[size_t(a)] > s.domain_min[size_t(a)]))
      throw Error("domain.max: must exceed domain.min on every axis");
  // the 2D layer (its lattice and walls) needs two spacings across; a scene without 2D water
  // and without 2D sources (which feed 2D water) has no 2D layer and does not
  const float s2 = s.params.spacing_2d;
  if ((!s.water_2d.empty() || !s.sources_2d.empty()) &&
      ((s.domain_max[0] - s.domain_min[0]) < 2 * s2 || (s.domain_max[2] - s.domain_min[2]) < 2 * s2))
    throw Error("domain: narrower than two 2D particle spacings (spacing_2d = " +
                std::to_string(s2) + ") and the scene has " +
                (s.water_2d.empty() ? "2D sources (sources_2d)" : "2D water (water_2d)"));
  if (s.water_2d.empty() && s.water_3d.empty() && s.emitters.empty())
    throw Error("no water: the scene needs at least one water_2d region, water_3d body or emitter");
  if (s.terrain.type == TerrainDesc::Type::HeightMap && (s.terrain.nx < 2 || s.terrain.nz < 2))
    throw Error("terrain: the height map needs at least 2x2 samples");

  const float x0 = s.domain_min[0], x1 = s.domain_max[0], z0 = s.domain_min[2], z1 = s.domain_max[2];
  const float eps = 1e-5f * std::max(x1 - x0, z1 - z0);
  for (size_t k = 0; k < s.obstacles.size(); ++k) {
    const Obstacle& o = s.obstacles[k];
    const std::string p = "obstacles[" + std::to_string(k) + "]";
    if (o.type == Obstacle::Type::Box) {
      if (o.max_x < x0 || o.min_x > x1 || o.max_z < z0 || o.min_z > z1)
        throw Error(p + ": lies outside the domain");
    } else if (o.cx + o.radius < x0 || o.cx - o.radius > x1 || o.cz + o.radius < z0 ||
               o.cz - o.radius > z1) {
      throw Error(p + ": lies outside the domain");
    }
  }
  auto in_obstacle_2d = [&](float x, float z) {
    for (const Obstacle& o : s.obstacles) {
      if (o.type == Obstacle::Type::Box) {
        if (x >= o.min_x && x <= o.max_x && z >= o.min_z && z <= o.max_z) return true;
      } else if ((x - o.cx) * (x - o.cx) + (z - o.cz) * (z - o.cz) <= o.radius * o.radius) {
        return true;
      }
    }
    return false;
  };
  for (size_t k = 0; k < s.water_2d.size(); ++k) {
    const Water2D& w = s.water_2d[k];
    const std::string p = "water_2d[" + std::to_string(k) + "]";
    float a0, a1, b0, b1;
    if (w.shape == Water2D::Shape::Rectangle) {
      a0 = w.min_x; a1 = w.max_x; b0 = w.min_z; b1 = w.max_z;
    } else {
      a0 = w.cx - w.radius; a1 = w.cx + w.radius; b0 = w.cz - w.radius; b1 = w.cz + w.radius;
    }
    if (a0 < x0 - eps || a1 > x1 + eps || b0 < z0 - eps || b1 > z1 + eps)
      throw Error(p + ": extends outside the domain");
    // a region whose every sample point is inside obstacles holds no water
    bool any_free = false;
    for (int i = 0; i <= 8 && !any_free; ++i)
      for (int j = 0; j <= 8 && !any_free; ++j) {
        const float x = a0 + (a1 - a0) * float(i) / 8, z = b0 + (b1 - b0) * float(j) / 8;
        if (w.shape == Water2D::Shape::Disc &&
            (x - w.cx) * (x - w.cx) + (z - w.cz) * (z - w.cz) > w.radius * w.radius)
          continue;
        any_free = !in_obstacle_2d(x, z);
      }
    if (!any_free) throw Error(p + ": lies inside an obstacle");
    if (w.has_surface) {
      const float cx = 0.5f * (a0 + a1), cz = 0.5f * (b0 + b1);
      bool wet = false;
      for (int i = 0; i <= 8 && !wet; ++i)
        for (int j = 0; j <= 8 && !wet; ++j)
          wet = w.surface > terrain_height(s.terrain, a0 + (a1 - a0) * float(i) / 8,
                                           b0 + (b1 - b0) * float(j) / 8);
      (void)cx; (void)cz;
      if (!wet) throw Error(p + ".surface: lies below the terrain everywhere in the region (no water)");
    }
  }
  for (size_t k = 0; k < s.water_3d.size(); ++k) {
    const Water3D& w = s.water_3d[k];
    const std::string p = "water_3d[" + std::to_string(k) + "]";
    std::array<float, 3> lo, hi;
    if (w.shape == Water3D::Shape::Block) {
      lo = w.min; hi = w.max;
    } else {
      for (size_t a = 0; a < 3; ++a) { lo[a] = w.center[a] - w.radius; hi[a] = w.center[a] + w.radius; }
    }
    for (size_t a = 0; a < 3; ++a)
      if (lo[a] < s.domain_min[a] - eps || hi[a] > s.domain_max[a] + eps)
        throw Error(p + ": extends outside the domain");
    // corners and centre: inside an obstacle or below the terrain?
    for (int i = 0; i <= 4; ++i)
      for (int j = 0; j <= 4; ++j) {
        const float x = lo[0] + (hi[0] - lo[0]) * float(i) / 4, z = lo[2] + (hi[2] - lo[2]) * float(j) / 4;
        if (w.shape == Water3D::Shape::Sphere) {
          const float dx = x - w.center[0], dz = z - w.center[2];
          if (dx * dx + dz * dz > w.radius * w.radius) continue;
        }
        for (size_t ob = 0; ob < s.obstacles.size(); ++ob) {
          const Obstacle& o = s.obstacles[ob];
          const bool in = o.type == Obstacle::Type::Box
                              ? (x >= o.min_x && x <= o.max_x && z >= o.min_z && z <= o.max_z)
                              : ((x - o.cx) * (x - o.cx) + (z - o.cz) * (z - o.cz) <= o.radius * o.radius);
          if (in && lo[1] < o.top)
            throw Error(p + ": overlaps obstacles[" + std::to_string(ob) + "]");
        }
        if (lo[1] < terrain_height(s.terrain, x, z) && w.shape == Water3D::Shape::Block)
          throw Error(p + ": reaches below the terrain");
      }
    if (w.shape == Water3D::Shape::Sphere &&
        lo[1] < terrain_height(s.terrain, w.center[0], w.center[2]))
      throw Error(p + ": reaches below the terrain");
  }
  if (s.params.max_particles_3d == 0 && !s.water_3d.empty())
    throw Error("params.max_particles_3d: 0, but the scene holds water_3d bodies");
}

}  // namespace swsph
