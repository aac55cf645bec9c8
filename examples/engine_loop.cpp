// An engine's loop around swsph: the embedding guide of README.md, built and run by the tests.
//
//   engine_loop [SCENE] [--backend B] [--frames N] [--steps-per-frame K] [--render-every R]
//               [--out DIR]
//
// The harbour of scenes/harbour.json: each frame the "game" steers a boat along a scripted loop
// (its heave follows the water's force), lets a crate float and bob (the engine integrates it
// from Solver::body_force), sweeps the quay's hose (a 3D emitter), reads the water height under a
// buoy (a water query), and every R frames meshes and renders the water to a PNG.
// Half way it saves the game, loads the save into a second solver, runs both for a frame and
// checks that the loaded one continues bit for bit; the loop then goes on with the loaded one.
// Per-frame statistics go to standard output. Exit status 0 when everything held.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>

#include "swsph/swsph.hpp"

namespace {

struct Options {
  std::string scene = "scenes/harbour.json";
  std::string backend = "auto";
  std::string out = "engine_loop_out";
  int frames = 8, steps_per_frame = 8, render_every = 4;
};

Options parse(int argc, char** argv) {
  Options o;
  for (int k = 1; k < argc; ++k) {
    const std::string a = argv[k];
    auto value = [&]() -> std::string {
      if (k + 1 >= argc) throw swsph::Error(a + ": expected a value");
      return argv[++k];
    };
    if (a == "--backend") o.backend = value();
    else if (a == "--frames") o.frames = std::atoi(value().c_str());
    else if (a == "--steps-per-frame") o.steps_per_frame = std::atoi(value().c_str());
    else if (a == "--render-every") o.render_every = std::atoi(value().c_str());
    else if (a == "--out") o.out = value();
    else if (!a.empty() && a[0] != '-') o.scene = a;
    else throw swsph::Error("unknown option " + a);
  }
  if (o.frames < 2 || o.steps_per_frame < 1 || o.render_every < 1)
    throw swsph::Error("--frames must be at least 2, --steps-per-frame and --render-every at least 1");
  return o;
}

constexpr double kPi = 3.14159265358979;

// The hose sweeps its direction about the vertical by +-0.4 rad, once in 3 s.
swsph::Emitter3D hose_at(const swsph::Emitter3D& base, double t) {
  swsph::Emitter3D e = base;
  const float a = 0.4f * float(std::sin(2.0 * kPi * t / 3.0));
  const float c = std::cos(a), s = std::sin(a);
  e.direction[0] = c * base.direction[0] + s * base.direction[2];
  e.direction[2] = -s * base.direction[0] + c * base.direction[2];
  return e;
}

// A body the engine integrates: its mass and the water's force, gravity along -y. The boat's
// path is scripted in x and z (yaw along its track); the crate is free in x, y and z.
struct Floating {
  swsph::Body body;
  float mass;
  bool scripted;  // x, z and yaw follow the loop
};

// The boat's loop: an ellipse around the basin's centre, one lap in 10 s.
void steer(const swsph::Scene& scene, double t, swsph::Body& b) {
  const float cx = 0.5f * (scene.domain_min[0] + scene.domain_max[0]);
  const float cz = 0.5f * (scene.domain_min[2] + scene.domain_max[2]);
  const float rx = 0.3f * (scene.domain_max[0] - scene.domain_min[0]);
  const float rz = 0.25f * (scene.domain_max[2] - scene.domain_min[2]);
  const double w = 2.0 * kPi / 10.0, a = w * t;
  b.position[0] = cx + rx * float(std::cos(a));
  b.position[2] = cz + rz * float(std::sin(a));
  b.velocity[0] = -rx * float(w * std::sin(a));
  b.velocity[2] = rz * float(w * std::cos(a));
  b.yaw = float(std::atan2(-b.velocity[2], b.velocity[0]));  // the body's x axis along the track
}

void integrate(swsph::Solver& s, int index, Floating& f) {
  const swsph::BodyForce w = s.body_force(index);
  const float dt = s.params().dt, g = s.params().gravity;
  swsph::Body& b = f.body;
  b.velocity[1] += dt * (w.force[1] / f.mass - g);
  b.position[1] += dt * b.velocity[1];
  if (f.scripted) {
    steer(s.scene(), s.time(), b);
  } else {
    for (int k : {0, 2}) {
      b.velocity[k] += dt * w.force[k] / f.mass;
      b.position[k] += dt * b.velocity[k];
    }
  }
  s.set_body(index, b);
}

bool same_particles(const swsph::Snapshot& a, const swsph::Snapshot& b) {
  return a.x2 == b.x2 && a.z2 == b.z2 && a.mass2 == b.mass2 && a.x3 == b.x3 && a.y3 == b.y3 &&
         a.z3 == b.z3 && a.id3 == b.id3;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    const Options o = parse(argc, argv);
    const swsph::Scene scene = swsph::load_scene(o.scene);
    auto solver = std::make_unique<swsph::Solver>(scene, o.backend);
    std::printf("engine_loop: %s on %s (%s), %ld 2D particles\n", scene.name.c_str(),
                solver->backend_name().c_str(), solver->device_name().c_str(),
                solver->counters().n2d);
    // the game's hose: the scene's first emitter, or a new one over the middle
    swsph::Emitter3D base;
    for (int k = 0; k < 3; ++k) base.position[k] = 0.5f * (scene.domain_min[k] + scene.domain_max[k]);
    base.direction[0] = 1.0f;
    base.speed = 2.5f;
    base.radius = 2.0f * scene.params.spacing_3d;
    int hose = 0;
    if (solver->emitters().empty()) hose = solver->add_emitter(base);
    else base = solver->emitters()[0];
    // the boat (0.8 x 0.15 x 0.3 m, 400 kg/m^3) and the crate (0.3 m cube, 600 kg/m^3), let go at
    // their Archimedes drafts below the water's surface at the start
    swsph::WaterSample still;
    const float mid[2] = {0.5f * (scene.domain_min[0] + scene.domain_max[0]),
                          0.5f * (scene.domain_min[2] + scene.domain_max[2])};
    solver->sample_water(mid, 1, &still);
    Floating boat{{}, 400.0f * 0.8f * 0.15f * 0.3f, true}, crate{{}, 600.0f * 0.027f, false};
    boat.body.half_extents[0] = 0.4f;
    boat.body.half_extents[1] = 0.075f;
    boat.body.half_extents[2] = 0.15f;
    steer(scene, 0.0, boat.body);
    boat.body.position[1] = still.surface - 0.4f * 0.15f + 0.075f;
    for (float& h : crate.body.half_extents) h = 0.15f;
    crate.body.position[0] = mid[0] - 0.5f;
    crate.body.position[1] = still.surface - 0.6f * 0.3f + 0.15f + 0.05f;  // dropped 5 cm high
    crate.body.position[2] = mid[1];
    const int boat_k = solver->add_body(boat.body), crate_k = solver->add_body(crate.body);
    const float buoy[2] = {0.5f * (scene.domain_min[0] + scene.domain_max[0]) + 1.0f,
                           0.5f * (scene.domain_min[2] + scene.domain_max[2])};
    const swsph::Camera cam = swsph::scene_camera(scene);
    std::unique_ptr<swsph::Mesher> mesher =
        swsph::create_mesher(solver->backend_name() == "cuda" ? "cuda" : "cpu");
    swsph::MeshParams mp;
    swsph::Mesh mesh;
    std::string mkdir = "mkdir -p '" + o.out + "'";
    if (std::system(mkdir.c_str()) != 0) throw swsph::Error("cannot create " + o.out);
    int rendered = 0;
    bool restored_ok = true;
    std::printf("frame   time_s   n3d  emitted  deleted  boat_y_m  crate_y_m  buoy_surface_m\n");
    for (int frame = 0; frame < o.frames; ++frame) {
      if (frame == o.frames / 2) {
        // save the game, load it into a new solver, check that both go on alike
        const std::string save = o.out + "/game.state";
        solver->save(save);
        auto loaded = std::make_unique<swsph::Solver>(scene, o.backend);
        loaded->restore(save);
        for (int n = 0; n < o.steps_per_frame; ++n) {
          for (swsph::Solver* s : {solver.get(), loaded.get()}) {
            Floating b = boat, c = crate;  // the same engine state drives both
            s->step();
            integrate(*s, boat_k, b);
            integrate(*s, crate_k, c);
            if (s == loaded.get()) {
              boat = b;
              crate = c;
            }
          }
        }
        restored_ok = same_particles(solver->snapshot(), loaded->snapshot());
        std::printf("saved and loaded %s at step %ld: the loaded game %s\n", save.c_str(),
                    loaded->steps() - o.steps_per_frame,
                    restored_ok ? "continues bit for bit" : "DIFFERS");
        solver = std::move(loaded);
      } else {
        solver->set_emitter(hose, hose_at(base, solver->time()));
        for (int n = 0; n < o.steps_per_frame; ++n) {
          solver->step();
          integrate(*solver, boat_k, boat);
          integrate(*solver, crate_k, crate);
        }
      }
      swsph::WaterSample w;
      solver->sample_water(buoy, 1, &w);
      const swsph::Counters c = solver->counters();
      std::printf("%5d %8.3f %5ld %8ld %8ld %9.4f %10.4f %15.4f\n", frame, solver->time(), c.n3d,
                  c.emitted, c.deleted, boat.body.position[1], crate.body.position[1], w.surface);
      if ((frame + 1) % o.render_every == 0) {
        mesher->mesh(swsph::snapshot_points(solver->snapshot(), scene.params), cam, mp, &mesh);
        char name[64];
        std::snprintf(name, sizeof name, "/frame_%04d.png", frame);
        swsph::render_png(o.out + name, mesh, scene, cam);
        ++rendered;
      }
    }
    std::printf("engine_loop: %d frames, %d pictures in %s\n", o.frames, rendered, o.out.c_str());
    return restored_ok ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "engine_loop: error: %s\n", e.what());
    return 2;
  }
}
