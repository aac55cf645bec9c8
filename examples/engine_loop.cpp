// An engine's loop around swsph: the embedding guide of README.md, built and run by the tests.
//
//   engine_loop [SCENE] [--backend B] [--frames N] [--steps-per-frame K] [--render-every R]
//               [--out DIR]
//
// Each frame the "game" moves a hose (a 3D emitter) along a scripted circle, reads the water
// height under a buoy (a water query), and every R frames meshes and renders the water to a PNG.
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
  std::string scene = "scenes/fountain.json";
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

// The hose's scripted path: a circle of radius 0.6 m around the domain's centre, one turn in
// 4 s, tilted outwards.
swsph::Emitter3D hose_at(const swsph::Scene& scene, const swsph::Emitter3D& base, double t) {
  swsph::Emitter3D e = base;
  const float cx = 0.5f * (scene.domain_min[0] + scene.domain_max[0]);
  const float cz = 0.5f * (scene.domain_min[2] + scene.domain_max[2]);
  const float a = float(2.0 * 3.14159265358979 * t / 4.0);
  e.position[0] = cx + 0.6f * std::cos(a);
  e.position[2] = cz + 0.6f * std::sin(a);
  e.direction[0] = 0.3f * std::cos(a);
  e.direction[1] = 1.0f;
  e.direction[2] = 0.3f * std::sin(a);
  return e;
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
    // the game's hose: the scene's first emitter, or a new one
    swsph::Emitter3D base;
    base.position[1] = scene.domain_min[1] + 0.3f * (scene.domain_max[1] - scene.domain_min[1]);
    base.speed = 2.5f;
    base.radius = 2.0f * scene.params.spacing_3d;
    int hose = 0;
    if (solver->emitters().empty()) hose = solver->add_emitter(hose_at(scene, base, 0.0));
    else base = solver->emitters()[0];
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
    std::printf("frame   time_s   n3d  emitted  deleted  added_kg  removed_kg  buoy_surface_m\n");
    for (int frame = 0; frame < o.frames; ++frame) {
      if (frame == o.frames / 2) {
        // save the game, load it into a new solver, check that both go on alike
        const std::string save = o.out + "/game.state";
        solver->save(save);
        auto loaded = std::make_unique<swsph::Solver>(scene, o.backend);
        loaded->restore(save);
        solver->run(o.steps_per_frame);
        loaded->run(o.steps_per_frame);
        restored_ok = same_particles(solver->snapshot(), loaded->snapshot());
        std::printf("saved and loaded %s at step %ld: the loaded game %s\n", save.c_str(),
                    loaded->steps() - o.steps_per_frame,
                    restored_ok ? "continues bit for bit" : "DIFFERS");
        solver = std::move(loaded);
      } else {
        solver->set_emitter(hose, hose_at(scene, base, solver->time()));
        solver->run(o.steps_per_frame);
      }
      swsph::WaterSample w;
      solver->sample_water(buoy, 1, &w);
      const swsph::Counters c = solver->counters();
      std::printf("%5d %8.3f %5ld %8ld %8ld %9.3f %11.3f %15.4f\n", frame, solver->time(), c.n3d,
                  c.emitted, c.deleted, c.mass_added_2d, c.mass_removed_2d, w.surface);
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
