"""The reduced lip's inertial swing (``model.reduced_lip.swing``, :func:`cupmech.model.cup.swing._lip_swing`).

The pseudo-rigid lip is massless; the ANCF lip is not, and when an impact decelerates its holder
a free edge swings towards the surface (0.3-0.5 mm at 1500 m/s^2): on the MD-Gripper the
neighbouring cup's high edge seals that way. The reduced lip carries one damped mode per edge,
fitted to the free ANCF lip (:func:`cupmech.model.lipfit.swing_from_full`, stored in
``data/reduced_lip_table.toml``).

Closed forms: the mode's step response and its static limit under a translation and a rigid
rotation of the holder; beam theory for the fitting procedure (a cantilever without the hoop
springs); convergence of the fit in the element count and of the kernel in the step size
(asserted rate); validation of the shipped table against the ANCF lip.
"""

import math

import numpy as np
import pytest

import cupmech
from cupmech.model import cup as C


@pytest.fixture(scope="module")
def cst():
    c = C.cup_constants(cupmech.load_cup(), cupmech.load_model_params())
    assert c.sw_omega > 0.0, "the default model has the swing"
    return C.pack_constants(c)[0], c


def _drive(cst, vel, dt, n, ox=0.0, oy=-0.0657, nx=0.0, ny=-1.0):
    """Run the swing kernel over the velocity history ``vel(t) -> (vx, vy, om)``; returns times
    and the side frames' tip deviations (n, 2, 2): [step, side, (u_s, n)]."""
    s = np.zeros(C.N_STATE)
    out = []
    for i in range(n + 1):
        t = i * dt
        vx, vy, om = vel(t)
        C._lip_swing(cst, s, ox, oy, nx, ny, vx, vy, om, dt)
        out.append([[s[C.S_SW_E0], s[C.S_SW_E0 + 1]], [s[C.S_SW_E1], s[C.S_SW_E1 + 1]]])
    return np.arange(n + 1) * dt, np.array(out)


def _step_response(c, xs, t):
    w, z = c.sw_omega, c.sw_zeta
    sig, wd = z * w, w * math.sqrt(1.0 - z * z)
    return xs * (1.0 - np.exp(-sig * t) * (np.cos(wd * t) + sig / wd * np.sin(wd * t)))


def test_step_response_is_the_damped_mode(cst):
    """Closed form: a holder decelerated at a constant A (moving along the cup axis n towards
    the surface) loads the lip by A along n; the edge answers with the step response of its
    mode, x = C a (1 - exp(-sigma t) (cos wd t + sigma / wd sin wd t)), exactly at the steps
    (the kernel steps the mode exactly for a load held over the step); both sides alike."""
    packed, c = cst
    A, dt = 1500.0, 2e-4
    t, e = _drive(packed, lambda t: (0.0, -1.0 + A * t, 0.0), dt, 200)
    uu, un, nu, nn = c.sw_c
    # the first call stores the velocity; each later call applies the difference quotient over
    # the step it advances, so e(t_i) is the step response at t_i
    tt = t
    for side in (0, 1):
        assert e[:, side, 0] == pytest.approx(_step_response(c, un * A, tt), rel=1e-9, abs=1e-15)
        assert e[:, side, 1] == pytest.approx(_step_response(c, nn * A, tt), rel=1e-9, abs=1e-15)
    # towards the surface (n is the cup axis out of the mouth), overshooting the static C a
    assert nn * A > 0.3e-3 and e[:, 0, 1].max() > 1.5 * nn * A
    # static limit
    _, e = _drive(packed, lambda t: (0.0, -1.0 + A * t, 0.0), dt, 2000)
    assert e[-1, 0] == pytest.approx([un * A, nn * A], rel=1e-6)


def test_rigid_rotation_loads_the_lips_centrifugally(cst):
    """Closed form: a holder spinning at a constant rate about its centre (the MD wheel's
    slider, cup 65.7 mm from the pivot) loads each lip by om^2 r at its mid point; the static
    deviation is C (om^2 r) in the side frame."""
    packed, c = cst
    om, dt = 30.0, 2e-4
    ox, oy, nx, ny = 0.0, -0.0657, 0.0, -1.0
    _, e = _drive(packed, lambda t: (0.0, 0.0, om), dt, 2000, ox, oy, nx, ny)
    ux, uy = -ny, nx
    r_m, h_m = 0.5 * (c.r0 + c.R_tip), 0.5 * c.h_l
    uu, un, nu, nn = c.sw_c
    for k, sg in enumerate((1.0, -1.0)):
        rx, ry = ox + sg * r_m * ux - h_m * nx, oy + sg * r_m * uy - h_m * ny
        lu, ln = om**2 * (rx * sg * ux + ry * sg * uy), om**2 * (rx * nx + ry * ny)
        assert e[-1, k] == pytest.approx([uu * lu + un * ln, nu * lu + nn * ln], rel=1e-6)


def test_swing_converges_in_the_step_at_second_order(cst):
    """Convergence: a half-sine deceleration pulse of 2 ms (1.5 m/s stopped, about the fast
    impacts' first contact); the tip deviation at the pulse's end and 1 ms later, at steps
    h = 4e-4 .. 5e-5 s against 6.25e-6 s. Each call advances the mode over the step that ends
    at its time with that step's mean acceleration (the velocity's difference quotient), exact
    for a load held over the step: a midpoint rule in the load, second order; asserted rate
    1.7-2.5 (the coarsest step, 0.4 ms against the 3.2 ms period, is outside the asymptotic
    range and left out of the rate)."""
    packed, c = cst
    T, V = 2e-3, 1.5

    def vel(t):
        return (0.0, -V + (V * 0.5 * (1.0 - math.cos(math.pi * t / T)) if t < T else V), 0.0)

    def at(dt, times):
        t, e = _drive(packed, vel, dt, int(round(4e-3 / dt)))
        return np.array([np.interp(x, t, e[:, 0, 1]) for x in times])

    times = (2e-3, 3e-3)
    ref = at(6.25e-6, times)
    errs = [float(np.max(np.abs(at(h, times) - ref))) for h in (4e-4, 2e-4, 1e-4, 5e-5)]
    rates = [math.log2(a / b) for a, b in zip(errs[1:], errs[2:])]
    assert all(1.7 < r < 2.5 for r in rates), (errs, rates)
    # at the production step (2e-4 s) within 3 % of the swing's size
    assert errs[1] < 0.03 * float(np.max(np.abs(ref)))


def test_fit_recovers_the_cantilever_of_beam_theory():
    """Beam theory: without its hoop springs the ANCF lip is a clamped cantilever; under a
    uniform acceleration load the fit must return its first frequency 1.8751^2 sqrt(EI / (rho A
    L^4)) and its static tip deflection rho A a L^4 / (8 EI) normal to the lip (and a negligible
    stretch along it), within 1 % (4 elements; 0.2 % and 0.4 % measured). The load is 10 m/s^2:
    without the hoop springs 1000 m/s^2 bends the lip by half its length."""
    from cupmech.model.lip import lip_mount, lip_section
    from cupmech.model.lipfit import swing_from_full

    cup = cupmech.load_cup()
    sec = lip_section(cup)
    sw = swing_from_full(4, foundation=False, duration=0.06, step=2e-5, accel=10.0)
    w1 = 1.8751**2 * math.sqrt(sec.EI / (sec.rho_A * sec.length**4))
    assert sw["omega_rad_s"] == pytest.approx(w1, rel=0.01)
    _, ang = lip_mount(cup, +1)
    e = np.array([math.cos(ang), -math.sin(ang)])          # lip direction in (u_s, n)
    f = np.array([-e[1], e[0]])
    comp = sec.rho_A * sec.length**4 / (8.0 * sec.EI)
    Cm = np.array(sw["compliance_s2"])
    assert f @ Cm @ f == pytest.approx(comp, rel=0.01)
    assert abs(e @ Cm @ e) < 5e-3 * comp and abs(e @ Cm @ f) < 5e-3 * comp and abs(f @ Cm @ e) < 5e-3 * comp


def test_fit_converges_in_the_element_count():
    """Convergence: the swing mode of the lip with its hoop springs at 4 and 8 elements per side
    agrees within 0.1 % (frequency, compliance)."""
    from cupmech.model.lipfit import swing_from_full

    a, b = swing_from_full(4), swing_from_full(8)
    assert a["omega_rad_s"] == pytest.approx(b["omega_rad_s"], rel=1e-3)
    assert np.array(a["compliance_s2"]) == pytest.approx(np.array(b["compliance_s2"]), rel=1e-3, abs=1e-10)


def test_table_is_the_ancf_swing():
    """Validation: the shipped table's swing mode is the ANCF lip's (``swing_from_full`` at the
    table's element count) within 0.5 % (the table rounds to 6 digits; stale when the lip design
    or the ANCF lip changes: rerun ``python -m cupmech.model.lipfit --write``). The damping is
    the ANCF lip's Rayleigh beta = 2 zeta / omega_est at the fitted frequency, beta omega / 2,
    within 10 %."""
    from cupmech.model.lip import lip_section
    from cupmech.model.lipfit import swing_from_full

    w, z, cm = C.lip_swing()
    sw = swing_from_full(4)
    assert w == pytest.approx(sw["omega_rad_s"], rel=5e-3)
    assert z == pytest.approx(sw["zeta"], rel=5e-3)
    assert np.array(cm) == pytest.approx(np.ravel(sw["compliance_s2"]), rel=5e-3)
    model = cupmech.load_model_params()
    beta = 2.0 * model.lip.damping_ratio / lip_section(cupmech.load_cup()).first_frequency()
    assert z == pytest.approx(0.5 * beta * w, rel=0.1)


def test_broken_swing_is_refused(tmp_path):
    from cupmech.errors import CupmechInputError

    base = 'depth_m = [0.0, 0.001]\nforce_N = [0.0, 0.1]\npressure_length_m = [0.003, 0.004]\n'
    bad = tmp_path / "bad.toml"
    bad.write_text(base + 'swing_omega_rad_s = -1.0\nswing_zeta = 0.03\nswing_compliance_s2 = [[1e-7, 0.0], [0.0, 1e-7]]\n')
    with pytest.raises(CupmechInputError, match="swing_omega_rad_s"):
        C.lip_swing(str(bad))
