"""Chamber volume of the reduced cup with ``model.reduced_lip.chamber_volume = "lip_section"``.

* ``test_closed_form_*``: the section volume of an undeformed cup against the frustum and slab it
  reduces to;
* ``test_definition_*``: the same chamber definition as the full model's ANCF lips
  (:func:`cupmech.model.lip._chamber_half_volumes`), on straight lips sampled as the full model
  samples its centre lines (no Exudyn needed);
* ``test_validation_*``: the reduced chamber against the ANCF lips' in a quasi-static experiment
  (:func:`cupmech.model.lipfit.sealed_pull_volumes`).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import cupmech
from cupmech.model.cup import _packed, _section_volume, cup_constants


def _model(kind):
    m = cupmech.load_model_params()
    return m.model_copy(update={"reduced_lip": m.reduced_lip.model_copy(update={"chamber_volume": kind})})


@pytest.fixture(scope="module")
def cc():
    return cup_constants(cupmech.load_cup(), _model("lip_section"), m_ref=0.945 / 4.0)


@pytest.mark.parametrize("height", [0.0005, 0.0015, 0.004])
def test_closed_form_aligned_cup_above_the_surface(cc, height):
    """Undeformed aligned cup, lip centre-line tips ``height`` above the surface (outer faces
    ``height - t/2`` above it): the truncated cone of the lip from root to tip plus the trigger
    interior plus the disc of air under the mouth, pi R_tip^2 height."""
    cone = math.pi * cc.h_l / 3.0 * (cc.r0**2 + cc.r0 * cc.R_tip + cc.R_tip**2)
    want = cone + cc.v_dead + math.pi * cc.R_tip**2 * height
    got = _section_volume(_packed(cc)[0], 0.0, height, 0.0, -1.0, 0.0, 0.0)
    assert got == pytest.approx(want, rel=1e-12)


def test_closed_form_rest_and_open_volumes(cc):
    """rest_volume: the outer faces on the surface (slab t/2 under the mouth, +12.5 % on the
    cone: the ANCF chamber's excess at rest); open_volume: the cap, a cylinder t/2 + L under the
    mouth, which the section volume of an approaching cup reaches without a jump."""
    cone = cc.cone_volume(cc.h_l) + cc.v_dead
    slab = math.pi * cc.R_tip**2 * cc.tip_offset
    assert cc.rest_volume() == pytest.approx(cone + slab, rel=1e-12)
    assert cc.open_volume() == pytest.approx(cone + math.pi * cc.R_tip**2 * (cc.tip_offset + cc.L), rel=1e-12)
    cst = _packed(cc)[0]
    h_cap = cc.tip_offset + cc.L
    assert _section_volume(cst, 0.0, h_cap - 1e-6, 0.0, -1.0, 0.0, 0.0) == pytest.approx(cc.open_volume(), rel=1e-3)
    assert _section_volume(cst, 0.0, 2.0 * h_cap, 0.0, -1.0, 0.0, 0.0) == pytest.approx(cc.open_volume(), rel=1e-12)


def _full_definition(cc, Cx, Cy, nx, ny, m=33):
    """The full model's chamber volume of two straight (undeformed) lip sides, sampled at m
    points from root to tip: :func:`cupmech.model.lip._chamber_half_volumes` plus the trigger
    interior."""
    from cupmech.model.lip import _chamber_half_volumes

    ux, uy = -ny, nx
    a0 = np.array([Cx - cc.h_l * nx, Cy - cc.h_l * ny])
    ax = np.array([nx, ny])
    pos, a0s, axs = [], [], []
    for sg in (1.0, -1.0):
        us = sg * np.array([ux, uy])
        e = math.sin(cc.alpha0) * us + math.cos(cc.alpha0) * ax
        root = a0 + cc.r0 * us
        pos.append(root[None, :] + np.linspace(0.0, cc.L, m)[:, None] * e[None, :])
        a0s.append(a0)
        axs.append(ax)
    v = _chamber_half_volumes(np.array(pos), np.array(a0s), np.array(axs), np.zeros(2), np.array([0.0, 1.0]),
                              cc.tip_offset, cc.tip_offset + cc.L)
    return float(v.sum()) + cc.v_dead


@pytest.mark.parametrize("tilt_deg", [0.0, 8.0, 20.0])
@pytest.mark.parametrize("depth", [-2.0e-3, 0.0, 1.0e-3, 2.5e-3])
def test_definition_matches_the_full_models_chamber(cc, tilt_deg, depth):
    """Straight lips of a cup tilted by ``tilt_deg``, its mouth centre ``depth`` below the
    surface (a lip edge crossing the surface: the reduced lip would bend, here both keep the
    undeformed shape so that only the volume definition is compared)."""
    t = math.radians(tilt_deg)
    nx, ny = math.sin(t), -math.cos(t)
    Cy = cc.tip_offset - depth
    got = _section_volume(_packed(cc)[0], 0.0, Cy, nx, ny, 0.0, 0.0)
    assert got == pytest.approx(_full_definition(cc, 0.0, Cy, nx, ny), rel=1e-9)


@pytest.mark.parametrize("tilt_deg", [0.0, 20.0, 35.0, 60.0])
def test_definition_is_continuous_in_the_pose(cc, tilt_deg):
    """The volume varies continuously with the cup's height and tilt, also where a lip lies
    parallel to the surface (tilt = 90 deg - cone angle, 35 deg for the SS-Cup: closing a free
    lip at its lowest point, as the ANCF read-out does, jumps there by ~700 mm^3, and the open
    chamber's pressure then rang step by step) and from far above down to a pressed edge: no
    change larger than 25 mm^3 between heights 10 um apart or tilts 0.01 deg apart (the smooth
    slopes are ~7 mm^3 there: the mouth area times 10 um)."""
    cst = _packed(cc)[0]
    base = math.radians(tilt_deg)
    for Cy in np.linspace(0.03, -0.002, 321):
        vs = []
        for dt in (-1e-4, 0.0, 1e-4):
            t = base + math.radians(dt * 100.0)
            vs.append(_section_volume(cst, 0.0, Cy, math.sin(t), -math.cos(t), 0.0, 0.0))
        assert max(vs) - min(vs) < 25e-9, (Cy, vs)
    ys = np.linspace(0.03, -0.002, 3201)
    v = np.array([_section_volume(cst, 0.0, y, math.sin(base), -math.cos(base), 0.0, 0.0) for y in ys])
    assert np.max(np.abs(np.diff(v))) < 25e-9, np.max(np.abs(np.diff(v)))


def _growth(vols, v_dead=0.0):
    """Relative growth of each chamber volume over the first (``v_dead`` added to each)."""
    return [(v + v_dead) / (vols[0] + v_dead) - 1.0 for v in vols]


@pytest.fixture(scope="module", params=[20e3, 60e3], ids=["20kPa", "60kPa"])
def pulled(request, cc):
    """Relative chamber growth at 0 and 2 mm of lift of a sealed cup under the vacuum ``param``,
    both chambers as the impact models count them (the ANCF lips' volume plus the trigger-cup
    interior ``v_dead``): ``(ANCF lips, reduced lip section)``."""
    from cupmech.model.lipfit import sealed_pull_volumes

    full = sealed_pull_volumes(request.param, (0.0, 2.0), fidelity="full")
    section = sealed_pull_volumes(request.param, (0.0, 2.0), fidelity="reduced")
    assert all(np.isfinite(full + section)), (full, section)
    return _growth(full, cc.v_dead), _growth(section)


def test_validation_sealed_cup_holds_its_seal_over_2_mm_of_lift(pulled):
    """Both lip models keep a cup sealed under 20-60 kPa over 2 mm of lift (the quasi-static
    pull-off heights are 2.0-3.9 mm, fidelity notes of impact-0.8.0; the fixture checks that
    every volume is finite, i.e. sealed)."""
    full, section = pulled
    assert full[1] > 0.2 and section[1] > 0.0, (full, section)


@pytest.mark.xfail(strict=True, reason=(
    "known gap of the lip section alone (chamber_pull = 'section'): pulled 0 -> 2 mm under 20 / 60 kPa, the ANCF chamber (lips plus the "
    "trigger interior, 595 mm^3, as the full impact model counts it) grows by 33 % / 22 % (2459 -> 3260, "
    "2050 -> 2494 mm^3), the reduced section by 7 % at both (3186 -> 3422 mm^3). It is the lip's shape, "
    "not the tip's travel: both tips move inwards (60 kPa: ANCF 14.0 -> 12.3 mm, pseudo-rigid 15.0 -> "
    "13.1 mm), but the vacuum lays the ANCF lip flat on the surface from r = 11.5 mm to its tip, and it "
    "peels up as the holder lifts, while the pseudo-rigid lip's shape is fixed by the pose (its lips "
    "hold 2592 mm^3 against the collapsed ANCF lips' 1455). So the section alone makes too little "
    "passive vacuum when the cup is pulled with its trigger shut (fidelity set seed 3, MD #48: -14.6 "
    "against -27 kPa); the rejected chamber_pull = 'ancf_growth' added the difference (docs/validation.md, "
    "Rejected options)"))
def test_validation_section_alone_grows_with_the_lift_like_the_ancf_lips(pulled):
    """A sealed cup pulled off the surface makes its own vacuum from the growth of its chamber,
    ``p / p0 = V0 / V`` for a shut trigger; tolerance: the relative growth over 2 mm of lift
    within 30 % of the ANCF lips' (a passive vacuum within ~30 %)."""
    full, section = pulled
    assert abs(section[1] - full[1]) <= 0.3 * full[1], (section[1], full[1])

