"""Mass of a gripper design from its trimesh solids and their materials' densities.

The solids are :func:`cupmech.mesh.wheel.gripper_meshes` (every cup's outer cup, trigger cup and
holder, and the wheel's slider or the fixed mount). The outer and trigger cups are the cup
file's rubber (``materials.rubber_density``); the holders and the slider / mount are printed
photopolymer, whose density the explore study's ``[mass]`` table gives with its source.
"""

from __future__ import annotations

import functools
import json

__all__ = ["solid_masses", "gripper_mass"]

_RUBBER = ("outer", "trigger")


def solid_masses(gripper, holder_density: float, wheel_density: float, sections: int = 64) -> dict:
    """``{solid name: mass [kg]}`` of a gripper design (volumes of its watertight meshes)."""
    from cupmech.mesh.wheel import gripper_meshes

    rho_r = gripper.cup.materials.rubber_density
    out = {}
    for name, m in gripper_meshes(gripper, sections).items():
        part = name.rpartition("/")[2]
        rho = rho_r if part in _RUBBER else (holder_density if part == "holder" else wheel_density)
        out[name] = float(m.volume) * rho
    return out


@functools.lru_cache(maxsize=256)
def _mass(payload: str) -> float:
    from cupmech.design import load_gripper
    from cupmech.simulate.impact import load_impact_designs

    p = json.loads(payload)
    g = load_impact_designs(load_gripper(p["path"]), overrides=p["overrides"])["gripper"]
    return sum(solid_masses(g, p["rho_h"], p["rho_w"], p["sections"]).values())


def gripper_mass(study, params: dict) -> float:
    """Mass [kg] of the explore study's gripper with the design ``params`` [SI]."""
    ovr = {k: v for k, v in study.overrides(params).items() if k.partition(":")[0] in _gripper_stems(study)}
    m = study.mass
    payload = json.dumps({"path": study.base.designs[0].path, "overrides": ovr, "rho_h": m.holder_density.value,
                          "rho_w": m.wheel_density.value, "sections": m.sections}, sort_keys=True)
    return _mass(payload)


def _gripper_stems(study) -> tuple[str, str]:
    from pathlib import Path

    from cupmech.design import load_gripper

    g = load_gripper(study.base.designs[0].path)
    return Path(g.path).stem, Path(g.cup.path).stem
