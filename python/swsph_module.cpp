// Python bindings (pybind11) over the public C++ API: scenes from files, JSON text or dicts, the
// solver, particle arrays as NumPy copies, CUDA device arrays through __cuda_array_interface__,
// counters, parameters, saved states and pictures. See docs/packaging.md, "Python".
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <algorithm>
#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "swsph/swsph.hpp"

namespace py = pybind11;
using namespace swsph;

namespace {

// n x k float array copied from k equally long vectors (columns)
py::array_t<float> columns(const std::vector<const std::vector<float>*>& cols, size_t n) {
  const size_t k = cols.size();
  py::array_t<float> a({n, k});
  auto w = a.mutable_unchecked<2>();
  for (size_t i = 0; i < n; ++i)
    for (size_t j = 0; j < k; ++j) w(i, j) = cols[j] ? (*cols[j])[i] : 0.0f;
  return a;
}

template <class T>
py::array_t<T> vector_copy(const std::vector<T>& v) {
  py::array_t<T> a(v.size());
  std::copy(v.begin(), v.end(), a.mutable_data());
  return a;
}

Scene scene_from(const py::object& o) {
  if (py::isinstance<Scene>(o)) return o.cast<Scene>();
  if (py::isinstance<py::dict>(o)) {
    const std::string text = py::module_::import("json").attr("dumps")(o).cast<std::string>();
    return parse_scene(text, "scene dict");
  }
  if (py::isinstance<py::str>(o) || py::hasattr(o, "__fspath__"))
    return load_scene(py::str(py::module_::import("os").attr("fspath")(o)).cast<std::string>());
  throw py::type_error("scene: expected a swsph.Scene, a dict or a path");
}

// A CUDA device array handed to CuPy, Numba or PyTorch without a copy (__cuda_array_interface__,
// version 3), valid until the next step.
struct CudaArray {
  uintptr_t ptr;
  std::vector<size_t> shape;
  std::string typestr;
  uintptr_t stream;
  py::object owner;  // the Solver: kept alive while the array is
  py::dict interface() const {
    py::dict d;
    d["shape"] = py::tuple(py::cast(shape));
    d["typestr"] = typestr;
    d["data"] = py::make_tuple(ptr, true);  // read-only
    d["version"] = 3;
    d["strides"] = py::none();
    d["stream"] = stream ? py::object(py::int_(stream)) : py::object(py::none());
    return d;
  }
};

py::dict params_dict(const Params& p) {
  py::dict d;
  for (const ParamInfo& info : params_table()) {
    if (info.type == ParamInfo::Type::Choice)
      d[info.name.c_str()] = get_param_string(p, info.name);
    else if (info.type == ParamInfo::Type::Bool)
      d[info.name.c_str()] = get_param(p, info.name) != 0.0;
    else if (info.type == ParamInfo::Type::Int)
      d[info.name.c_str()] = long(get_param(p, info.name));
    else
      d[info.name.c_str()] = get_param(p, info.name);
  }
  return d;
}

}  // namespace

namespace {
Source2D source_2d(std::array<float, 2> center, float radius, float rate, bool enabled) {
  Source2D q;
  q.center_x = center[0];
  q.center_z = center[1];
  q.radius = radius;
  q.rate = rate;
  q.enabled = enabled;
  return q;
}
Emitter3D emitter_3d(std::array<float, 3> position, std::array<float, 3> direction, float speed,
                     float radius, bool enabled) {
  Emitter3D e;
  for (int k = 0; k < 3; ++k) {
    e.position[k] = position[k];
    e.direction[k] = direction[k];
  }
  e.speed = speed;
  e.radius = radius;
  e.enabled = enabled;
  return e;
}
Body body_of(const std::string& shape, std::array<float, 3> half, std::array<float, 3> position,
             float yaw, std::array<float, 3> velocity, float yaw_rate) {
  if (shape != "box" && shape != "cylinder")
    throw Error("body: shape '" + shape + "' is not one of box, cylinder");
  return make_body(shape == "box" ? Body::Shape::Box : Body::Shape::Cylinder, half.data(),
                   position.data(), yaw, velocity.data(), yaw_rate);
}
}  // namespace

PYBIND11_MODULE(swsph, m) {
  m.doc() = "swsph: hybrid 2D shallow-water SPH + 3D Position Based Fluids water (CPU and CUDA)";
  m.attr("__version__") = SWSPH_VERSION;
  py::register_exception<Error>(m, "Error", PyExc_RuntimeError);
  m.def("available_backends", &available_backends, "Backends usable on this machine.");
  m.def("cuda_unavailable_reason", &cuda_unavailable_reason);
  m.def("run_time_params", &run_time_params, "Parameters a running solver may change.");

  py::class_<Scene>(m, "Scene", "A scene: domain, terrain, water, parameters (see docs/scene-format.md).")
      .def_readonly("name", &Scene::name)
      .def_readonly("description", &Scene::description)
      .def_readonly("default_steps", &Scene::default_steps)
      .def_property_readonly("domain_min", [](const Scene& s) { return s.domain_min; })
      .def_property_readonly("domain_max", [](const Scene& s) { return s.domain_max; })
      .def_property_readonly("params", [](const Scene& s) { return params_dict(s.params); });
  m.def("load_scene", &load_scene, py::arg("path"), "Reads and validates a scene file.");
  m.def("parse_scene", &parse_scene, py::arg("json_text"), py::arg("origin") = "scene text");
  m.def("scene_from_dict", [](const py::dict& d) { return scene_from(d); }, py::arg("scene"));

  py::class_<CudaArray>(m, "CudaArray", "A device array (__cuda_array_interface__ v3).")
      .def_property_readonly("__cuda_array_interface__", &CudaArray::interface)
      .def_property_readonly("shape", [](const CudaArray& a) { return py::tuple(py::cast(a.shape)); })
      .def_property_readonly("ptr", [](const CudaArray& a) { return a.ptr; });

  py::class_<Solver>(m, "Solver")
      .def(py::init([](const py::object& scene, const std::string& backend) {
             return std::make_unique<Solver>(scene_from(scene), backend);
           }),
           py::arg("scene"), py::arg("backend") = "auto",
           "Builds a solver from a Scene, a dict or a path; backend 'cpu', 'cuda', 'cuda:N' or "
           "'auto'.")
      .def("step", [](Solver& s, int n) { s.run(n); }, py::arg("n") = 1,
           "Advances n steps (holding the GIL: a solver is not for two threads at once).")
      .def_property_readonly("time", &Solver::time)
      .def_property_readonly("steps", &Solver::steps)
      .def_property_readonly("backend", &Solver::backend_name)
      .def_property_readonly("device", &Solver::device_name)
      .def_property_readonly("scene", &Solver::scene, py::return_value_policy::copy)
      .def_property_readonly("params", [](const Solver& s) { return params_dict(s.scene().params); })
      .def("counters",
           [](const Solver& s) {
             const Counters c = s.counters();
             py::dict d;
             d["n2d"] = c.n2d;
             d["n3d"] = c.n3d;
             d["n_ghosts"] = c.n_ghosts;
             d["n_boundary"] = c.n_boundary;
             d["spawned"] = c.spawned;
             d["refused_spawns"] = c.refused_spawns;
             d["deleted"] = c.deleted;
             d["ghosts_dropped"] = c.ghosts_dropped;
             d["peak_n3d"] = c.peak_n3d;
             d["emitted"] = c.emitted;
             d["refused_emissions"] = c.refused_emissions;
             d["mass_added_2d"] = c.mass_added_2d;
             d["mass_removed_2d"] = c.mass_removed_2d;
             d["landed"] = c.landed;
             d["refused_landings"] = c.refused_landings;
             d["splits"] = c.splits;
             d["refused_splits"] = c.refused_splits;
             return d;
           })
      .def("particles_2d",
           [](const Solver& s) {
             const Snapshot sn = s.snapshot();
             const size_t n = sn.x2.size();
             py::dict d;
             d["position"] = columns({&sn.x2, &sn.y2, &sn.z2}, n);  // y: the surface height
             d["velocity"] = columns({&sn.vx2, nullptr, &sn.vz2}, n);
             d["depth"] = vector_copy(sn.depth2);
             d["mass"] = vector_copy(sn.mass2);
             d["id"] = vector_copy(sn.id2);
             return d;
           },
           "2D particles (copies): position (n, 3) with y the surface height, velocity (n, 3), "
           "depth, mass, id.")
      .def("particles_3d",
           [](const Solver& s) {
             const Snapshot sn = s.snapshot();
             const size_t n = sn.x3.size();
             py::dict d;
             d["position"] = columns({&sn.x3, &sn.y3, &sn.z3}, n);
             d["velocity"] = columns({&sn.vx3, &sn.vy3, &sn.vz3}, n);
             py::array_t<float> mass(n);
             std::fill_n(mass.mutable_data(), n, s.scene().params.mass_3d());
             d["mass"] = mass;
             d["id"] = vector_copy(sn.id3);
             return d;
           },
           "3D particles (copies): position (n, 3), velocity (n, 3), mass, id.")
      .def("ghosts",
           [](const Solver& s) {
             const Snapshot sn = s.snapshot();
             return columns({&sn.xg, &sn.yg, &sn.zg}, sn.xg.size());
           })
      .def("device_arrays",
           [](const py::object& self) {
             const Solver& s = self.cast<const Solver&>();
             if (s.backend_name() != "cuda")
               throw Error("device_arrays: the '" + s.backend_name() + "' backend has none");
             const DeviceArrays a = s.device_arrays();
             const Counters c = s.counters();  // the live 3D and ghost counts
             const uintptr_t st = reinterpret_cast<uintptr_t>(a.cuda_stream);
             auto arr = [&](const void* p, size_t n, size_t k, const char* t) {
               return CudaArray{reinterpret_cast<uintptr_t>(p),
                                k == 1 ? std::vector<size_t>{n} : std::vector<size_t>{n, k}, t, st,
                                self};
             };
             const size_t n2 = size_t(a.n2), n3 = size_t(c.n3d), ng = size_t(c.n_ghosts);
             py::dict d;
             d["x2"] = arr(a.x2, n2, 2, "<f4");
             d["u2"] = arr(a.u2, n2, 2, "<f4");
             d["surface2"] = arr(a.surface2, n2, 3, "<f4");
             d["depth2"] = arr(a.depth2, n2, 1, "<f4");
             d["mass2"] = arr(a.mass2, n2, 1, "<f4");
             d["id2"] = arr(a.id2, n2, 1, "<i4");
             d["x3"] = arr(a.x3, n3, 3, "<f4");
             d["v3"] = arr(a.v3, n3, 3, "<f4");
             d["id3"] = arr(a.id3, n3, 1, "<i4");
             d["ghosts"] = arr(a.ghosts, ng, 3, "<f4");
             return d;
           },
           "CUDA backend: the particle arrays on the device, valid until the next step.")
      .def("render",
           [](const Solver& s, int width, int height) {
             if (width < 2 || height < 2 || width > 16384 || height > 16384)
               throw Error("render: width and height must be within 2 .. 16384");
             Camera cam = scene_camera(s.scene());
             cam.width = width;
             cam.height = height;
             const std::unique_ptr<Mesher> mesher =
                 create_mesher(s.backend_name() == "cuda" ? "cuda" : "cpu");
             const Mesh mesh = mesher->mesh(snapshot_points(s.snapshot(), s.scene().params), cam,
                                            MeshParams::from_params(s.scene().params));
             const Image img = render_image(mesh, s.scene(), cam);
             py::array_t<uint8_t> rgb({size_t(img.height), size_t(img.width), size_t(3)});
             std::copy(img.rgb.begin(), img.rgb.end(), rgb.mutable_data());
             py::array_t<uint8_t> mask({size_t(img.height), size_t(img.width)});
             std::copy(img.mask.begin(), img.mask.end(), mask.mutable_data());
             return py::make_tuple(rgb, mask);
           },
           py::arg("width") = 640, py::arg("height") = 360,
           "Meshes the water (Screen Space Meshes) and renders it with the scene's camera: "
           "(rgb (h, w, 3) uint8, mask (h, w): 0 sky, 1 terrain, 2 water).")
      .def("set_param",
           [](Solver& s, const std::string& name, const py::object& value) {
             if (py::isinstance<py::bool_>(value))
               s.set_param(name, value.cast<bool>() ? "true" : "false");
             else if (py::isinstance<py::str>(value))
               s.set_param(name, value.cast<std::string>());
             else
               s.set_param(name, value.cast<double>());
           },
           py::arg("name"), py::arg("value"),
           "Sets a run-time parameter (swsph.run_time_params()) from the next step on.")
      .def("sample_water",
           [](const Solver& s, const py::array_t<float, py::array::c_style | py::array::forcecast>& xz) {
             if (xz.ndim() != 2 || xz.shape(1) != 2)
               throw Error("sample_water: expected an (n, 2) array of (x, z) points");
             const size_t n = size_t(xz.shape(0));
             std::vector<WaterSample> w(n);
             s.sample_water(xz.data(), n, w.data());
             py::array_t<float> surface(n), depth(n), velocity({n, size_t(2)});
             auto v = velocity.mutable_unchecked<2>();
             for (size_t k = 0; k < n; ++k) {
               surface.mutable_data()[k] = w[k].surface;
               depth.mutable_data()[k] = w[k].depth;
               v(k, 0) = w[k].vx;
               v(k, 1) = w[k].vz;
             }
             py::dict d;
             d["surface"] = surface;
             d["depth"] = depth;
             d["velocity"] = velocity;
             return d;
           },
           py::arg("xz"), "The 2D layer's surface height, depth and (vx, vz) at (n, 2) points.")
      .def("height_field",
           [](const Solver& s, int nx, int nz) {
             const HeightField h = s.height_field(nx, nz);
             auto grid = [&](const std::vector<float>& v) {
               py::array_t<float> a({size_t(h.nz), size_t(h.nx)});
               std::copy(v.begin(), v.end(), a.mutable_data());
               return a;
             };
             py::dict d;
             d["surface"] = grid(h.surface);
             d["depth"] = grid(h.depth);
             d["vx"] = grid(h.vx);
             d["vz"] = grid(h.vz);
             d["origin"] = py::make_tuple(h.x0, h.z0);
             d["spacing"] = py::make_tuple(h.dx, h.dz);
             return d;
           },
           py::arg("nx"), py::arg("nz"),
           "The 2D layer on an nx x nz grid over the domain: (nz, nx) arrays, origin, spacing.")
      .def("add_source_2d",
           [](Solver& s, std::array<float, 2> center, float radius, float rate, bool enabled) {
             return s.add_source_2d(source_2d(center, radius, rate, enabled));
           },
           py::arg("center"), py::arg("radius"), py::arg("rate"), py::arg("enabled") = true,
           "A 2D source (rate > 0, m^3/s) or sink (rate < 0) over a disc; returns its index.")
      .def("set_source_2d",
           [](Solver& s, int index, std::array<float, 2> center, float radius, float rate,
              bool enabled) { s.set_source_2d(index, source_2d(center, radius, rate, enabled)); },
           py::arg("index"), py::arg("center"), py::arg("radius"), py::arg("rate"),
           py::arg("enabled") = true)
      .def("add_emitter",
           [](Solver& s, std::array<float, 3> position, std::array<float, 3> direction, float speed,
              float radius, bool enabled) {
             return s.add_emitter(emitter_3d(position, direction, speed, radius, enabled));
           },
           py::arg("position"), py::arg("direction"), py::arg("speed"), py::arg("radius"),
           py::arg("enabled") = true,
           "A 3D emitter (a nozzle at position facing direction, speed m/s, radius m); returns "
           "its index.")
      .def("set_emitter",
           [](Solver& s, int index, std::array<float, 3> position, std::array<float, 3> direction,
              float speed, float radius, bool enabled) {
             s.set_emitter(index, emitter_3d(position, direction, speed, radius, enabled));
           },
           py::arg("index"), py::arg("position"), py::arg("direction"), py::arg("speed"),
           py::arg("radius"), py::arg("enabled") = true)
      .def("add_body",
           [](Solver& s, const std::string& shape, std::array<float, 3> half,
              std::array<float, 3> position, float yaw, std::array<float, 3> velocity,
              float yaw_rate) {
             return s.add_body(body_of(shape, half, position, yaw, velocity, yaw_rate));
           },
           py::arg("shape"), py::arg("half_extents"), py::arg("position"), py::arg("yaw") = 0.0f,
           py::arg("velocity") = std::array<float, 3>{0, 0, 0}, py::arg("yaw_rate") = 0.0f,
           "A body (\"box\" or \"cylinder\") the water acts on; returns its index.")
      .def("set_body",
           [](Solver& s, int index, const std::string& shape, std::array<float, 3> half,
              std::array<float, 3> position, float yaw, std::array<float, 3> velocity,
              float yaw_rate) {
             s.set_body(index, body_of(shape, half, position, yaw, velocity, yaw_rate));
           },
           py::arg("index"), py::arg("shape"), py::arg("half_extents"), py::arg("position"),
           py::arg("yaw") = 0.0f, py::arg("velocity") = std::array<float, 3>{0, 0, 0},
           py::arg("yaw_rate") = 0.0f)
      .def("body_force",
           [](const Solver& s, int index) {
             const BodyForce f = s.body_force(index);
             py::dict d;
             d["force"] = std::array<float, 3>{f.force[0], f.force[1], f.force[2]};
             d["torque"] = std::array<float, 3>{f.torque[0], f.torque[1], f.torque[2]};
             d["displaced_volume"] = f.displaced_volume;
             return d;
           },
           py::arg("index"), "What the water did to body `index` in the last step.")
      .def("save", &Solver::save, py::arg("path"))
      .def("restore", &Solver::restore, py::arg("path"))
      .def("write_frame",
           [](const Solver& s, const std::string& path, bool ghosts) {
             const std::string ext = path.size() > 4 ? path.substr(path.size() - 4) : "";
             if (ext == ".ply") write_ply(path, s.snapshot(), ghosts);
             else if (ext == ".vtp") write_vtp(path, s.snapshot(), ghosts);
             else throw Error("write_frame: '" + path + "': expected a .ply or .vtp file name");
           },
           py::arg("path"), py::arg("ghosts") = false);
}
