"""STEP plug meshes through trimesh + cascadio (skipped when cascadio is not installed)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from solver.contact import load_mesh
from solver.errors import InputError

pytest.importorskip("cascadio")

_LENGTH_UNITS = {
    "mm": ["(LENGTH_UNIT() NAMED_UNIT(*) SI_UNIT(.MILLI.,.METRE.))"],
    "m": ["(LENGTH_UNIT() NAMED_UNIT(*) SI_UNIT($,.METRE.))"],
    # conversion-based unit: the length unit is the last of these entities
    "inch": ["(LENGTH_UNIT() NAMED_UNIT(*) SI_UNIT(.MILLI.,.METRE.))",
             "LENGTH_MEASURE_WITH_UNIT(LENGTH_MEASURE(25.4),{0})",
             "DIMENSIONAL_EXPONENTS(1.,0.,0.,0.,0.,0.,0.)",
             "(CONVERSION_BASED_UNIT('INCH',{1}) LENGTH_UNIT() NAMED_UNIT({2}))"],
}


def _real(x: float) -> str:
    return f"{float(x):.6f}"                  # STEP reals need a decimal point


def step_boxes(boxes, unit: str = "mm") -> str:
    """ISO 10303-21 (AP214) text of axis-aligned boxes, one MANIFOLD_SOLID_BREP each.

    ``boxes`` holds ``(origin, size)`` pairs in ``unit``. Every box is a CLOSED_SHELL of 6
    planar ADVANCED_FACEs (PLANE with the outward normal, loops counter-clockwise seen
    from outside) over 12 LINE edges and 8 vertices.
    """
    ents: list[str] = []

    def add(text: str) -> str:
        ents.append(text)
        return f"#{len(ents)}"

    app = add("APPLICATION_CONTEXT('automotive design')")
    add(f"APPLICATION_PROTOCOL_DEFINITION('international standard','automotive_design',"
        f"2000,{app})")
    pctx = add(f"PRODUCT_CONTEXT('',{app},'mechanical')")
    prod = add(f"PRODUCT('box','box','',({pctx}))")
    pdf = add(f"PRODUCT_DEFINITION_FORMATION('','',{prod})")
    pdc = add(f"PRODUCT_DEFINITION_CONTEXT('part definition',{app},'design')")
    pd = add(f"PRODUCT_DEFINITION('design','',{pdf},{pdc})")
    pds = add(f"PRODUCT_DEFINITION_SHAPE('','',{pd})")
    refs: list[str] = []
    for text in _LENGTH_UNITS[unit]:
        refs.append(add(text.format(*refs)))
    length = refs[-1]
    angle = add("(NAMED_UNIT(*) PLANE_ANGLE_UNIT() SI_UNIT($,.RADIAN.))")
    solid = add("(NAMED_UNIT(*) SI_UNIT($,.STERADIAN.) SOLID_ANGLE_UNIT())")
    unc = add(f"UNCERTAINTY_MEASURE_WITH_UNIT(LENGTH_MEASURE(1.E-07),{length},"
              "'distance_accuracy_value','')")
    ctx = add(f"(GEOMETRIC_REPRESENTATION_CONTEXT(3) GLOBAL_UNCERTAINTY_ASSIGNED_CONTEXT"
              f"(({unc})) GLOBAL_UNIT_ASSIGNED_CONTEXT(({length},{angle},{solid}))"
              " REPRESENTATION_CONTEXT('',''))")

    def point(p) -> str:
        return add(f"CARTESIAN_POINT('',({','.join(_real(c) for c in p)}))")

    def direction(d) -> str:
        return add(f"DIRECTION('',({','.join(_real(c) for c in d)}))")

    items = []
    for origin, size in boxes:
        corner = {b: np.asarray(origin, float) + np.array(b) * np.asarray(size, float)
                  for b in itertools.product((0, 1), repeat=3)}
        vertex = {b: add(f"VERTEX_POINT('',{point(c)})") for b, c in corner.items()}
        edge = {}
        for a, b in itertools.combinations(sorted(corner), 2):
            if sum(x != y for x, y in zip(a, b, strict=True)) != 1:
                continue                              # not an edge of the box
            d = corner[b] - corner[a]
            n = float(np.linalg.norm(d))
            vec = add(f"VECTOR('',{direction(d / n)},{_real(n)})")
            line = add(f"LINE('',{point(corner[a])},{vec})")
            edge[a, b] = add(f"EDGE_CURVE('',{vertex[a]},{vertex[b]},{line},.T.)")
        faces = []
        for axis, side in itertools.product(range(3), (0, 1)):
            normal = np.zeros(3)
            normal[axis] = 1.0 if side else -1.0
            u = np.roll([1.0, 0.0, 0.0], axis + 1)
            v = np.cross(normal, u)
            quad = [b for b in corner if b[axis] == side]
            centre = np.mean([corner[b] for b in quad], axis=0)
            quad.sort(key=lambda b: np.arctan2((corner[b] - centre) @ v,
                                               (corner[b] - centre) @ u))
            oriented = []
            for a, b in zip(quad, quad[1:] + quad[:1], strict=True):
                key, sense = ((a, b), ".T.") if (a, b) in edge else ((b, a), ".F.")
                oriented.append(add(f"ORIENTED_EDGE('',*,*,{edge[key]},{sense})"))
            loop = add(f"EDGE_LOOP('',({','.join(oriented)}))")
            bound = add(f"FACE_OUTER_BOUND('',{loop},.T.)")
            place = add(f"AXIS2_PLACEMENT_3D('',{point(centre)},{direction(normal)},"
                        f"{direction(u)})")
            plane = add(f"PLANE('',{place})")
            faces.append(add(f"ADVANCED_FACE('',({bound}),{plane},.T.)"))
        shell = add(f"CLOSED_SHELL('',({','.join(faces)}))")
        items.append(add(f"MANIFOLD_SOLID_BREP('',{shell})"))
    items.append(add(f"AXIS2_PLACEMENT_3D('',{point((0, 0, 0))},{direction((0, 0, 1))},"
                     f"{direction((1, 0, 0))})"))
    rep = add(f"ADVANCED_BREP_SHAPE_REPRESENTATION('',({','.join(items)}),{ctx})")
    add(f"SHAPE_DEFINITION_REPRESENTATION({pds},{rep})")
    data = "\n".join(f"#{i}={text};" for i, text in enumerate(ents, start=1))
    return ("ISO-10303-21;\nHEADER;\nFILE_DESCRIPTION(('box'),'2;1');\n"
            "FILE_NAME('box.step','2024-01-01T00:00:00',(''),(''),'','','');\n"
            "FILE_SCHEMA(('AUTOMOTIVE_DESIGN { 1 0 10303 214 1 1 1 1 }'));\nENDSEC;\n"
            f"DATA;\n{data}\nENDSEC;\nEND-ISO-10303-21;\n")


BOX_MM = ((0.0, 0.0, 0.0), (30.0, 20.0, 50.0))     # 30 x 20 x 50 mm


def _write(tmp_path, name: str, text: str):
    path = tmp_path / name
    path.write_text(text)
    return path


@pytest.mark.parametrize("suffix", [".step", ".stp", ".STEP"])
def test_step_box_in_metres(tmp_path, suffix):
    path = _write(tmp_path, f"plug{suffix}", step_boxes([BOX_MM], "mm"))
    mesh = load_mesh(path, 1e-3, field="plugs[0].mesh")
    # float32 intermediate (GLB): about 1e-8 m rounding
    np.testing.assert_allclose(mesh.bounds, [[0, 0, 0], [0.03, 0.02, 0.05]], atol=1e-7)
    assert mesh.is_watertight
    assert mesh.volume == pytest.approx(0.03 * 0.02 * 0.05, rel=1e-5)
    assert len(mesh.faces) == 12                     # 6 planar faces, 2 triangles each


def test_step_unit_comes_from_file_not_unit_scale(tmp_path):
    """The STEP length unit is honoured; unit_scale (mesh_unit) is not applied."""
    mm = load_mesh(_write(tmp_path, "mm.step", step_boxes([BOX_MM], "mm")), 1e-3)
    for scale in (1.0, 1e-3, 0.0254):
        again = load_mesh(_write(tmp_path, "mm.step", step_boxes([BOX_MM], "mm")), scale)
        np.testing.assert_allclose(again.bounds, mm.bounds, atol=0)
    metres = step_boxes([((0, 0, 0), (0.03, 0.02, 0.05))], "m")
    m = load_mesh(_write(tmp_path, "m.step", metres), 1e-3)
    np.testing.assert_allclose(m.bounds, mm.bounds, atol=1e-7)
    inch = load_mesh(_write(tmp_path, "in.step", step_boxes([((0, 0, 0), (1, 2, 3))], "inch")),
                     1.0)
    np.testing.assert_allclose(inch.extents, [0.0254, 0.0508, 0.0762], atol=1e-7)


def test_step_bodies_are_merged(tmp_path):
    second = ((100.0, 0.0, 0.0), (10.0, 10.0, 10.0))
    path = _write(tmp_path, "two.step", step_boxes([BOX_MM, second], "mm"))
    mesh = load_mesh(path, 1e-3)
    np.testing.assert_allclose(mesh.bounds, [[0, 0, 0], [0.11, 0.02, 0.05]], atol=1e-7)
    assert mesh.is_watertight and len(mesh.split(only_watertight=True)) == 2
    assert mesh.volume == pytest.approx(3e-5 + 1e-6, rel=1e-5)


@pytest.mark.parametrize("text", [
    "",
    "this is not a STEP file",
    step_boxes([BOX_MM])[:2000],                      # truncated inside DATA
    "ISO-10303-21;\nHEADER;\nENDSEC;\nDATA;\nENDSEC;\nEND-ISO-10303-21;\n",
], ids=["empty", "garbage", "truncated", "no-entities"])
def test_broken_step_is_an_input_error(tmp_path, text):
    path = _write(tmp_path, "broken.step", text)
    with pytest.raises(InputError) as err:
        load_mesh(path, 1e-3, field="plugs[0].mesh")
    assert "broken.step" in str(err.value)
    assert err.value.field == "plugs[0].mesh"
