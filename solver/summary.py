"""A readable text summary of a scenario (``python -m solver check``)."""

from __future__ import annotations

from solver.library import DISPLAY_UNITS, PARAMETERS
from solver.scenario import Scenario
from solver.units import format_quantity


def _q(v: float, unit: str) -> str:
    return format_quantity(v, unit, digits=4, exact=False)


def _pose(ps) -> str:
    pos = ", ".join(_q(v, "mm") for v in ps.position)
    if ps.quat_wxyz is not None:
        rot = "quat_wxyz [" + ", ".join(f"{v:.4g}" for v in ps.quat_wxyz) + "]"
    else:
        rot = "rpy [" + ", ".join(_q(v, "deg") for v in ps.rpy) + "]"
    return f"[{pos}] {rot}"


def scenario_summary(sc: Scenario) -> str:
    s = sc.settings
    lines = [f"Scenario: {sc.name}  ({sc.path})", "",
             "Settings:",
             f"  waypoints {s.waypoints}, rod elements {s.elements}, friction μ = {s.friction:g},"
             f" pressure {s.pressure}, contact method {s.contact_method}",
             "  gravity [" + ", ".join(_q(v, "m/s^2") for v in s.gravity) + "]",
             "  mating wrench (EC) [" + ", ".join(_q(v, "N") for v in s.mating_wrench[:3])
             + ", " + ", ".join(_q(v, "N*m") for v in s.mating_wrench[3:]) + "]",
             f"  safety factor {s.safety_factor:g}"
             + (", discretisation check on (2× elements and sub-steps)" if s.verify else ""),
             ""]
    lines.append(f"Plugs ({len(sc.plugs)}):")
    for p in sc.plugs:
        cci = _pose(p.cci) if p.cci is not None else "default (on the axis at the back face)"
        lines.append(f"  {p.name}: mesh {p.mesh.name} ({p.mesh_unit}), CCI {cci}")
        for sp in p.surface_pairs:
            ja = sp.jaw_a.name if sp.jaw_a else f"{len(sp.jaw_a_faces)} faces"
            jb = sp.jaw_b.name if sp.jaw_b else f"{len(sp.jaw_b_faces)} faces"
            axis = ("grasp axis [" + ", ".join(f"{v:.3g}" for v in sp.grasp_axis) + "]"
                    if sp.grasp_axis else "grasp axis from the patch normals")
            lines.append(f"    surface pair {sp.name}: jaw a {ja}, jaw b {jb}, {axis}")
    lines += ["", f"Cables ({len(sc.cables)}):"]
    for c in sc.cables:
        src = f"type {c.type}" if c.type else "inline parameters"
        if c.type and c.overrides:
            src += " with inline " + ", ".join(k for k, _ in c.overrides)
        lines.append(f"  {c.name}: {src}, length {_q(c.length, 'm')}, "
                     f"plug a {c.plug_a or '-'}, plug b {c.plug_b or '-'}")
        lines.append("    " + ", ".join(f"{k} = {_q(c.parameters[k], DISPLAY_UNITS[k])}"
                                         for k in PARAMETERS))
        kind = c.trajectory_kind
        if kind == "automatic":
            lines.append(f"    trajectory: automatic, {s.waypoints} waypoints"
                         + (f", {len(c.delays)} delay(s)" if c.delays else ""))
            for tag, e in (("a", c.end_a), ("b", c.end_b)):
                if e is None:  # end_b = "free"
                    lines.append(f"      end {tag}: free (hangs from end a; no gripper {tag})")
                    continue
                lines.append(f"      end {tag}: supply {_pose(e.supply)}")
                lines.append(f"             mating {_pose(e.mating)}; removal "
                             f"{_q(e.removal_height, 'mm')}, pre-pose "
                             f"{_q(e.pre_pose_distance, 'mm')}")
            for dl in c.delays:
                lines.append(f"      delay gripper {dl.gripper}: WP {dl.from_waypoint}–"
                             f"{dl.to_waypoint} by {_q(dl.delay, 's')}")
        elif kind == "explicit waypoints":
            lines.append(f"    trajectory: explicit, {len(c.waypoints)} waypoints"
                         + (", end b free (no gripper b)" if c.free_end_b else ""))
        else:
            lines.append(f"    cable wrenches from table {c.wrench_table.name} "
                         "(rod model bypassed)")
    if sc.scene:
        lines += ["", f"Scene objects: {len(sc.scene)} (" + ", ".join(o.name for o in sc.scene)
                  + ")"]
    return "\n".join(lines)
