"""Markdown tables of every robot's numbers, read from the *compiled* MjModel.

    python scripts/mjcf_tables.py            # print the tables
    python scripts/mjcf_tables.py --write    # refresh the generated blocks of assets/mjcf/README.md
    python scripts/mjcf_tables.py --check    # exit 1 if the README's blocks are out of date

The README keeps each robot's block between ``<!-- tables:ROBOT -->`` and
``<!-- /tables:ROBOT -->``; ``tests/test_mjcf_models.py`` runs the check.
"""
from __future__ import annotations

import re
import sys
from pathlib import Path

import mujoco
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import assets  # noqa: E402

README = ROOT / "assets" / "mjcf" / "README.md"
_JOINT = {0: "free", 1: "ball", 2: "slide", 3: "hinge"}
_GEOM = {0: "plane", 2: "sphere", 3: "capsule", 6: "box"}


def _g(x) -> str:
    """Compact number: 4 significant digits, no trailing zeros."""
    x = float(x)
    if x == 0:
        return "0"
    return f"{x:.4g}"


def _v(v) -> str:
    return " ".join(_g(x) for x in np.ravel(v))


def _numeric(m, name):
    i = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_NUMERIC, name)
    if i < 0:
        return None
    a, n = m.numeric_adr[i], m.numeric_size[i]
    return m.numeric_data[a:a + n]


def _text(m, name):
    i = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_TEXT, name)
    if i < 0:
        return None
    a, n = m.text_adr[i], m.text_size[i]
    return bytes(m.text_data[a:a + n]).split(b"\0")[0].decode()


def tables(robot: str) -> str:
    m = mujoco.MjModel.from_xml_path(str(assets.mjcf_path(robot)))
    out = []
    integ = mujoco.mjtIntegrator(m.opt.integrator).name.replace("mjINT_", "").lower()
    cone = mujoco.mjtCone(m.opt.cone).name.replace("mjCONE_", "").lower()
    out.append(f"Compiled `{robot}` scene: nq = nv = {m.nq}, nu = {m.nu}, total mass "
               f"{_g(m.body_subtreemass[0])} kg, timestep {_g(m.opt.timestep)} s, integrator "
               f"`{integ}`, friction cone `{cone}`, gravity {_v(m.opt.gravity)} m/s².")
    out.append("")
    out.append("| body | parent | pos in parent (m) | mass (kg) | CoM in body (m) | principal inertia (kg m²) |")
    out.append("|---|---|---|---|---|---|")
    for b in range(1, m.nbody):
        out.append(f"| {m.body(b).name} | {m.body(m.body_parentid[b]).name} | {_v(m.body_pos[b])} | "
                   f"{_g(m.body_mass[b])} | {_v(m.body_ipos[b])} | {_v(m.body_inertia[b])} |")
    out.append("")
    out.append("| joint | type | body | axis | range | limited | damping | armature | stiffness | solreflimit |")
    out.append("|---|---|---|---|---|---|---|---|---|---|")
    for j in range(m.njnt):
        d = m.jnt_dofadr[j]
        unit = "m" if m.jnt_type[j] == 2 else "rad"
        rng = f"{_v(m.jnt_range[j])} {unit}" if np.any(m.jnt_range[j]) else "–"
        out.append(f"| {m.joint(j).name} | {_JOINT[int(m.jnt_type[j])]} | {m.body(m.jnt_bodyid[j]).name} | "
                   f"{_v(m.jnt_axis[j])} | {rng} | {'yes' if m.jnt_limited[j] else 'no'} | "
                   f"{_g(m.dof_damping[d])} | {_g(m.dof_armature[d])} | {_g(m.jnt_stiffness[j])} | "
                   f"{_v(m.jnt_solref[j]) if m.jnt_limited[j] else '–'} |")
    out.append("")
    out.append("| actuator | joint | type | gear | gain kp (N/m or N m/rad) | ctrlrange |")
    out.append("|---|---|---|---|---|---|")
    for a in range(m.nu):
        j = m.actuator_trnid[a, 0]
        position = m.actuator_biastype[a] == mujoco.mjtBias.mjBIAS_AFFINE
        kind = "position (series spring k_l (u − r))" if position else "motor (torque)"
        unit = "m" if position else ("N m" if m.jnt_type[j] == 3 else "N")
        kp = _g(m.actuator_gainprm[a, 0]) if position else "–"
        out.append(f"| {m.actuator(a).name} | {m.joint(j).name} | {kind} | {_g(m.actuator_gear[a, 0])} | "
                   f"{kp} | {_v(m.actuator_ctrlrange[a])} {unit} |")
    out.append("")
    out.append("| collision geom | body | type | size (m) | friction (slide, torsion, roll) | condim | solref | solimp |")
    out.append("|---|---|---|---|---|---|---|---|")
    for g in range(m.ngeom):
        if not (m.geom_contype[g] or m.geom_conaffinity[g]):
            continue
        t = _GEOM.get(int(m.geom_type[g]), str(m.geom_type[g]))
        size = _v(m.geom_size[g][: {"sphere": 1, "capsule": 2}.get(t, 3)])
        out.append(f"| {m.geom(g).name} | {m.body(m.geom_bodyid[g]).name} | {t} | {size} | "
                   f"{_v(m.geom_friction[g])} | {m.geom_condim[g]} | {_v(m.geom_solref[g])} | "
                   f"{_v(m.geom_solimp[g])} |")
    out.append("")
    sites = ", ".join(f"`{m.site(s).name}` ({m.body(m.site_bodyid[s]).name}, {_v(m.site_pos[s])})"
                      for s in range(m.nsite))
    out.append(f"Sites (body, position in body in m): {sites}.")
    out.append("")
    extras = []
    sc = _numeric(m, "soft_contact")
    if sc is not None:
        extras.append(f"`soft_contact` f0 = {_g(sc[0])} N, κ = {_g(sc[1])} N/m, υ̂ = {_g(sc[2])} m/s")
    sd = _numeric(m, "soft_contact_damping")
    if sd is not None:
        extras.append(f"`soft_contact_damping` c = {_g(sd[0])} s/m (Hunt–Crossley factor of the soft contact)")
    for name, what in (("stop_blend", "κ_s = {} 1/m"), ("stop_spring", "k_stop, b_stop = {} (N/m, N s/m)")):
        v = _numeric(m, name)
        if v is not None:
            extras.append(f"`{name}` " + what.format(_v(v)))
    t = _text(m, "stop_joints")
    if t is not None:
        extras.append(f"`stop_joints` = {t}")
    out.append("Planner/simulator custom data: " + ("; ".join(extras) if extras else "none") + ".")
    return "\n".join(out)


def _block(robot):
    return f"<!-- tables:{robot} -->\n{tables(robot)}\n<!-- /tables:{robot} -->"


def refreshed(text: str) -> str:
    for robot in assets.ROBOTS:
        pat = re.compile(rf"<!-- tables:{robot} -->.*?<!-- /tables:{robot} -->", re.S)
        if not pat.search(text):
            raise SystemExit(f"{README} lacks the <!-- tables:{robot} --> block")
        text = pat.sub(lambda _m: _block(robot), text)
    return text


def main(argv=None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if "--write" in args:
        README.write_text(refreshed(README.read_text()))
        return 0
    if "--check" in args:
        text = README.read_text()
        if refreshed(text) != text:
            print(f"{README} is out of date: run python scripts/mjcf_tables.py --write", file=sys.stderr)
            return 1
        return 0
    for robot in assets.ROBOTS:
        print(f"## {robot}\n\n{tables(robot)}\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
