"""The Python module (python/swsph_module.cpp), run by pytest from ctest with PYTHONPATH set to
the build's python/ folder: scenes from dicts and files, physics through the arrays (mass kept,
a dam-break front that advances, ids unique across kinds), errors as swsph.Error, saved states
that continue bit for bit, pictures, and the CUDA device arrays where a GPU is present."""
import os

import numpy as np
import pytest

import swsph

SOURCE = os.environ.get("SWSPH_SOURCE_DIR", os.path.join(os.path.dirname(__file__), "..", ".."))
SCENES = os.path.join(SOURCE, "scenes")

DAM = {
    "name": "python dam break",
    "domain": {"min": [-1, -0.5, -0.2], "max": [1, 1, 0.2]},
    "terrain": {"type": "flat", "height": 0},
    "water_2d": [{"shape": "rectangle", "min": [-1, -0.2], "max": [0, 0.2], "depth": 0.3}],
    "params": {"spacing_2d": 0.04, "dt": 0.002, "max_particles_3d": 0},
}


def test_version_and_backends():
    assert swsph.__version__.count(".") == 2
    assert "cpu" in swsph.available_backends()


def test_dam_break_from_a_dict_keeps_mass_and_advances():
    s = swsph.Solver(DAM, backend="cpu")
    p0 = s.particles_2d()
    n = s.counters()["n2d"]
    assert p0["position"].shape == (n, 3) and p0["velocity"].shape == (n, 3)
    assert p0["position"][:, 0].max() < 0.0  # all the water starts behind the dam at x = 0
    s.step(100)
    assert s.steps == 100 and abs(s.time - 0.2) < 1e-6
    p1 = s.particles_2d()
    assert p1["mass"].sum() == pytest.approx(p0["mass"].sum(), rel=1e-6)
    front = p1["position"][:, 0].max()
    # Ritter: the front runs at most 2 sqrt(g h0) = 3.43 m/s into the dry bed (0.69 m after 0.2 s);
    # the fixed smoothing length holds the front back
    assert 0.1 < front < 2 * np.sqrt(9.81 * 0.3) * 0.2
    assert np.isfinite(p1["position"]).all() and (p1["depth"] > 0).all()
    assert np.all(p1["velocity"][:, 1] == 0.0)  # the 2D layer moves in x and z only


def test_paper_scene_spawns_3d_particles_with_unique_ids():
    s = swsph.Solver(os.path.join(SCENES, "paper_scene1.json"), backend="cpu")
    s.step(20)
    c = s.counters()
    p2, p3 = s.particles_2d(), s.particles_3d()
    assert c["n3d"] > 0 and len(p3["id"]) == c["n3d"] and len(p2["id"]) == c["n2d"]
    assert c["spawned"] >= c["n3d"]
    ids = np.concatenate([p2["id"], p3["id"]])
    assert len(np.unique(ids)) == len(ids)  # unique across kinds
    assert p3["id"].min() >= len(p2["id"])
    assert s.ghosts().shape == (c["n_ghosts"], 3)
    assert s.params["spacing_2d"] == s.scene.params["spacing_2d"] > 0


def test_bad_input_raises_swsph_error_naming_the_problem(tmp_path):
    with pytest.raises(swsph.Error, match="domain"):
        swsph.Solver({"domain": 3})
    with pytest.raises(swsph.Error, match="no/such.json"):
        swsph.Solver("/no/such.json")
    with pytest.raises(swsph.Error, match="unknown backend 'metal'"):
        swsph.Solver(DAM, backend="metal")
    with pytest.raises(TypeError):
        swsph.Solver(42)
    s = swsph.Solver(DAM, backend="cpu")
    with pytest.raises(swsph.Error, match="device_arrays"):
        s.device_arrays()
    with pytest.raises(swsph.Error, match="width and height"):
        s.render(0, 10)
    with pytest.raises(swsph.Error, match="expected a .ply or .vtp"):
        s.write_frame(str(tmp_path / "frame.obj"))


def test_save_and_restore_continue_bit_for_bit(tmp_path):
    path = str(tmp_path / "state.swsph")
    a = swsph.Solver(os.path.join(SCENES, "paper_scene1.json"), backend="cpu")
    a.step(10)
    a.save(path)
    a.step(10)
    b = swsph.Solver(os.path.join(SCENES, "paper_scene1.json"), backend="cpu")
    b.restore(path)
    assert b.steps == 10
    b.step(10)
    for get in (swsph.Solver.particles_2d, swsph.Solver.particles_3d):
        pa, pb = get(a), get(b)
        for k in pa:
            assert np.array_equal(pa[k], pb[k]), k


def test_run_time_parameters():
    s = swsph.Solver(DAM, backend="cpu")
    assert "gravity" in swsph.run_time_params() and "spacing_2d" not in swsph.run_time_params()
    s.set_param("ext_accel_z", 0.5)
    s.set_param("wall_contact", "slip")
    assert s.params["ext_accel_z"] == 0.5 and s.params["wall_contact"] == "slip"
    with pytest.raises(swsph.Error, match="cannot change while the solver runs"):
        s.set_param("spacing_2d", 0.1)
    s.step(25)  # the wind pushes the layer along z at 0.5 m/s^2: after 0.05 s, 0.025 m/s
    # away from the walls across z (at z = -0.2 and 0.2 m), which the push drives water against
    p = s.particles_2d()
    inner = np.abs(p["position"][:, 2]) < 0.1
    assert p["velocity"][inner, 2].mean() == pytest.approx(0.025, rel=0.2)


def test_sources_and_emitters():
    s = swsph.Solver(os.path.join(SCENES, "paper_scene3.json"), backend="cpu")
    assert s.add_source_2d((5.0, 5.0), 0.5, 0.05) == 0
    assert s.add_emitter((5.0, 2.0, 5.0), (0.0, 1.0, 0.0), 2.0, 0.05) == 0
    with pytest.raises(swsph.Error, match="outside the domain"):
        s.add_source_2d((50.0, 5.0), 0.5, 0.05)
    s.step(50)
    c = s.counters()
    assert c["emitted"] > 0 and c["refused_emissions"] == 0
    assert c["mass_added_2d"] == pytest.approx(1000 * 0.05 * 50 * 0.005, rel=0.1)
    s.set_emitter(0, (5.0, 2.0, 5.0), (0.0, 1.0, 0.0), 2.0, 0.05, enabled=False)
    s.step(5)
    assert s.counters()["emitted"] == c["emitted"]


def test_bodies():
    s = swsph.Solver(os.path.join(SCENES, "paper_scene3.json"), backend="cpu")
    k = s.add_body("box", (0.3, 0.1, 0.3), (3.0, 0.55, 3.0))
    s.step(5)
    f = s.body_force(k)
    assert f["force"][1] > 0 and f["displaced_volume"] > 0
    with pytest.raises(swsph.Error, match="not one of box, cylinder"):
        s.add_body("sphere", (0.3, 0.1, 0.3), (3.0, 0.55, 3.0))


def test_water_queries():
    s = swsph.Solver(DAM, backend="cpu")
    w = s.sample_water(np.array([[-0.5, 0.0], [0.5, 0.0], [5.0, 0.0]]))
    assert w["depth"][0] == pytest.approx(0.3, rel=0.03)  # behind the dam
    assert w["depth"][1] == 0.0 and w["depth"][2] == 0.0  # the dry bed, outside the domain
    h = s.height_field(41, 9)
    assert h["depth"].shape == (9, 41) and h["spacing"][0] == pytest.approx(0.05)
    with pytest.raises(swsph.Error, match="expected an"):
        s.sample_water(np.zeros(3))


def test_render_shows_the_water():
    s = swsph.Solver(os.path.join(SCENES, "paper_scene1.json"), backend="cpu")
    rgb, mask = s.render(160, 90)
    assert rgb.shape == (90, 160, 3) and rgb.dtype == np.uint8 and mask.shape == (90, 160)
    water = mask == 2
    assert water.mean() > 0.05  # the pool fills a good part of the default view
    # water is drawn bluer than the sky-and-terrain rest of the picture
    assert rgb[water][:, 2].mean() > rgb[water][:, 0].mean()


def test_frames_written_from_python(tmp_path):
    s = swsph.Solver(DAM, backend="cpu")
    s.write_frame(str(tmp_path / "f.ply"))
    s.write_frame(str(tmp_path / "f.vtp"))
    head = open(tmp_path / "f.ply", "rb").read(200)
    assert head.startswith(b"ply\n") and b"element vertex %d" % s.counters()["n2d"] in head
    assert b"<VTKFile type=\"PolyData\"" in open(tmp_path / "f.vtp", "rb").read(300)


@pytest.mark.skipif("cuda" not in swsph.available_backends(), reason="no usable CUDA device")
def test_cuda_device_arrays_and_parity_of_counts():
    g = swsph.Solver(os.path.join(SCENES, "paper_scene1.json"), backend="cuda")
    c = swsph.Solver(os.path.join(SCENES, "paper_scene1.json"), backend="cpu")
    g.step(20)
    c.step(20)
    assert g.counters() == c.counters()
    d = g.device_arrays()
    k = g.counters()
    assert d["x3"].__cuda_array_interface__["shape"] == (k["n3d"], 3)
    assert d["x2"].__cuda_array_interface__["shape"] == (k["n2d"], 2)
    assert d["depth2"].__cuda_array_interface__["typestr"] == "<f4"
    assert d["x2"].ptr != 0
    assert np.array_equal(g.particles_2d()["depth"], c.particles_2d()["depth"])
