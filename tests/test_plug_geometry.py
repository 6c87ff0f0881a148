"""The parametric HV plug (resources/plugs) and its four surface pairs (paper figure 7)."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest
import trimesh

ROOT = Path(__file__).resolve().parent.parent
PLUGS = ROOT / "resources" / "plugs"
HV50 = PLUGS / "hv50"
PAIRS = ("sp1", "sp2", "sp3", "sp4")


def _load_script():
    name = "make_hv_plug"
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, PLUGS / "make_hv_plug.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def gen():
    return _load_script()


@pytest.fixture(scope="module")
def meshes() -> dict[str, trimesh.Trimesh]:
    """The committed STL files (mm, EC frame)."""
    names = ["plug"] + [f"{sp}_{s}" for sp in PAIRS for s in ("a", "b")]
    return {n: trimesh.load(HV50 / f"{n}.stl", force="mesh") for n in names}


def _face_keys(mesh: trimesh.Trimesh) -> set[tuple]:
    """Faces as cyclic-order-normalised vertex coordinate triples (keeps the winding)."""
    keys = set()
    for tri in np.asarray(mesh.triangles, dtype=np.float32):
        rows = [tuple(map(float, v)) for v in tri]
        k = min(range(3), key=lambda i: rows[i])
        keys.add(tuple(rows[k:] + rows[:k]))
    return keys


def test_plug_is_a_closed_outward_solid(meshes):
    plug = meshes["plug"]
    assert plug.is_watertight and plug.is_winding_consistent
    assert plug.volume > 0
    assert len(plug.split(only_watertight=False)) == 1


def test_plug_dimensions_and_frame(meshes, gen):
    p = gen.HVPlugParams()
    lo, hi = meshes["plug"].bounds
    assert hi[2] == pytest.approx(0.0, abs=1e-6)  # mating face at z = 0
    assert lo[2] == pytest.approx(-p.total_length, abs=1e-6)  # body towards -z
    width = hi[:2] - lo[:2]
    assert 30 <= width.max() <= 40 and 50 <= p.total_length <= 70
    # mating face centred on the axis
    c = meshes["plug"].triangles_center
    front = np.isclose(c[:, 2], 0.0)
    assert np.allclose(meshes["plug"].triangles[front][:, :, :2].reshape(-1, 2).mean(0), 0,
                       atol=0.5)
    # a 14 mm cable fits through the rear section
    assert 2 * p.rear_half_height > 14.0


def test_committed_files_match_the_generator(meshes, gen):
    built = gen.build_hv_plug()
    for name, mesh in meshes.items():
        assert _face_keys(mesh) == _face_keys(built[name]), name


def test_generator_writes_loadable_binary_stl(tmp_path, gen):
    paths = gen.write_hv_plug(tmp_path)
    assert sorted(p.name for p in paths) == sorted(f.name for f in HV50.glob("*.stl"))
    for path in paths:
        assert not path.read_bytes()[:5].lower().startswith(b"solid")
        assert path.read_bytes() == (HV50 / path.name).read_bytes()


@pytest.mark.parametrize("name", [f"{sp}_{s}" for sp in PAIRS for s in ("a", "b")])
def test_patch_faces_are_plug_faces(meshes, name):
    patch = meshes[name]
    assert 300 <= len(patch.faces) <= 2000
    assert _face_keys(patch) <= _face_keys(meshes["plug"])  # same vertices and winding
    # outward: normals point away from the plug axis
    c = patch.triangles_center.copy()
    c[:, 2] = 0
    assert np.all(np.einsum("ij,ij->i", patch.face_normals, c) > 0)


@pytest.mark.parametrize("sp", ["sp1", "sp3"])
def test_planar_patches_are_planar(meshes, sp):
    for side in ("a", "b"):
        patch = meshes[f"{sp}_{side}"]
        n = patch.face_normals
        assert np.allclose(n, n[0], atol=1e-6)
        d = (patch.vertices - patch.vertices[0]) @ n[0]
        assert np.allclose(d, 0.0, atol=1e-5)


@pytest.mark.parametrize("sp", ["sp2", "sp4"])
def test_curved_patches_are_cylindrical_and_finely_faceted(meshes, sp):
    for side in ("a", "b"):
        patch = meshes[f"{sp}_{side}"]
        r = np.linalg.norm(patch.vertices[:, :2], axis=1)
        assert np.allclose(r, r[0], rtol=1e-6)  # on a cylinder about the EC z axis
        n = patch.face_normals
        assert np.allclose(n[:, 2], 0, atol=1e-6)
        m = n.mean(0) / np.linalg.norm(n.mean(0))  # angles measured from the mean normal
        ang = np.degrees(np.arctan2(m[0] * n[:, 1] - m[1] * n[:, 0], n[:, :2] @ m[:2]))
        ang = np.unique(np.round(ang, 4))
        assert ang.max() - ang.min() > 45  # really curved (wraps ±30°)
        assert np.all(np.diff(np.sort(ang)) <= 3.0 + 1e-6)  # ≤ 3° per facet


@pytest.mark.parametrize("sp", PAIRS)
def test_pairs_face_each_other(meshes, sp):
    a, b = meshes[f"{sp}_a"], meshes[f"{sp}_b"]
    na = (a.face_normals * a.area_faces[:, None]).sum(0)
    nb = (b.face_normals * b.area_faces[:, None]).sum(0)
    na, nb = na / np.linalg.norm(na), nb / np.linalg.norm(nb)
    assert na @ nb == pytest.approx(-1.0, abs=1e-9)  # opposite outward normals
    ca, cb = a.centroid, b.centroid
    axis = (ca - cb) / np.linalg.norm(ca - cb)
    assert axis @ na == pytest.approx(1.0, abs=1e-9)  # jaw A on the + side of the grasp axis
    assert abs(ca[2] - cb[2]) < 1e-6 and np.allclose((ca + cb)[:2] / 2, 0, atol=1e-6)
    assert a.area == pytest.approx(b.area)


def test_axial_positions(meshes, gen):
    p = gen.HVPlugParams()
    z = {sp: meshes[f"{sp}_a"].bounds[:, 2] for sp in PAIRS}
    assert np.allclose(z["sp1"], z["sp2"]) and np.allclose(z["sp3"], z["sp4"])
    z_cci = -p.total_length
    dist = {sp: abs(meshes[f"{sp}_a"].centroid[2] - z_cci) for sp in PAIRS}
    assert max(dist["sp3"], dist["sp4"]) < min(dist["sp1"], dist["sp2"])
    # SP1/SP2 near the mating face, SP3/SP4 near the back face (CCI)
    assert dist["sp1"] > 0.6 * p.total_length and dist["sp3"] < 0.3 * p.total_length
    # patches do not overlap the front or back faces
    assert z["sp1"][1] < 0 and z["sp3"][0] > z_cci


def test_invalid_parameters(gen):
    with pytest.raises(ValueError, match="sp1_half_width"):
        gen.build_hv_plug(gen.HVPlugParams(sp1_half_width=14.0))
    with pytest.raises(ValueError, match="arc_pitch_deg"):
        gen.build_hv_plug(gen.HVPlugParams(arc_pitch_deg=5.0))
    with pytest.raises(ValueError, match="rear section"):
        gen.build_hv_plug(gen.HVPlugParams(rear_radius=25.0))


def test_other_parameters_still_closed(gen):
    d = gen.build_hv_plug(gen.HVPlugParams(housing_radius=17.0, housing_half_height=12.0,
                                           rear_radius=12.0, rear_half_height=9.0,
                                           sp1_half_width=8.0, sp3_half_width=5.0,
                                           arc_pitch_deg=3.0))
    plug = d["plug"]
    assert plug.is_watertight and plug.is_winding_consistent and plug.volume > 0
    assert all(len(d[n].faces) > 0 for n in d)
