"""Exact Riemann solvers (stiffened gas and Tait) against Toro's tables and physics.

Tolerances: Newton stops at a relative change of 1e-12 in the shifted star
pressure p_bar, so the two wave curves agree to ~1e-12 c in velocity; the jump
conditions and fan invariants are then checked to 1e-10 relative, which leaves
two orders of magnitude for round-off in the (up to 1e5) pressure ratios.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from sphale_cli.reference.exact_riemann import (
    RiemannState,
    StiffenedGasRiemann,
    TaitRiemann,
)

JUMP_RTOL = 1e-10


@pytest.fixture(autouse=True)
def _raise_on_floating_point_errors():
    with np.errstate(all="raise"):
        yield


@dataclass(frozen=True)
class Case:
    """A Riemann problem with the interface and time at which it is sampled."""

    solver: StiffenedGasRiemann | TaitRiemann
    left: RiemannState
    right: RiemannState
    x0: float
    t: float


def _stiffened(left, right, gamma, pc, x0, t) -> Case:
    left, right = RiemannState(*left), RiemannState(*right)
    return Case(StiffenedGasRiemann(left, right, gamma, pc), left, right, x0, t)


def _tait(left, right, x0, t, rho0=1000.0, c0=1466.0, gamma=7.0, p0=0.0) -> Case:
    (rho_l, u_l), (rho_r, u_r) = left, right
    solver = TaitRiemann(rho_l, u_l, rho_r, u_r, rho0, c0, gamma, p0)
    states = [RiemannState(rho, u, float(tait_pressure(solver, rho))) for rho, u in (left, right)]
    return Case(solver, *states, x0, t)


def tait_pressure(solver: TaitRiemann, rho):
    """The Tait EOS written out independently of the solver's shifted pressure."""
    b = solver.rho0 * solver.c0**2 / solver.gamma
    return b * ((np.asarray(rho) / solver.rho0) ** solver.gamma - 1.0) + solver.p0


def sound_speed(solver, rho, p):
    if isinstance(solver, TaitRiemann):
        return solver.c0 * (np.asarray(rho) / solver.rho0) ** (0.5 * (solver.gamma - 1.0))
    return np.sqrt(solver.gamma * (np.asarray(p) + solver.pc) / rho)


CASES = {
    # Toro, Table 4.1 (ideal gas, gamma = 1.4, x0 = 0.5) with his output times.
    "toro1_sod": lambda: _stiffened((1.0, 0.0, 1.0), (0.125, 0.0, 0.1), 1.4, 0.0, 0.5, 0.25),
    "toro2_123": lambda: _stiffened((1.0, -2.0, 0.4), (1.0, 2.0, 0.4), 1.4, 0.0, 0.5, 0.15),
    "toro3": lambda: _stiffened((1.0, 0.0, 1000.0), (1.0, 0.0, 0.01), 1.4, 0.0, 0.5, 0.012),
    "toro4": lambda: _stiffened((1.0, 0.0, 0.01), (1.0, 0.0, 100.0), 1.4, 0.0, 0.5, 0.035),
    "toro5": lambda: _stiffened(
        (5.99924, 19.5975, 460.894), (5.99242, -6.19633, 46.0950), 1.4, 0.0, 0.5, 0.035
    ),
    # The paper's stiffened-gas problem R2 on [0, 1].
    "R2": lambda: _stiffened((1100.0, 500.0, 5e9), (1000.0, 0.0, 1e5), 7.15, 3e8, 0.5, 7e-5),
    # The paper's Tait problem R1 on [0, 0.1].
    "R1": lambda: _tait((1100.0, 0.0), (1000.0, 0.0), 0.05, 1e-5),
    "tait_two_shocks_p0": lambda: _tait((1000.0, 30.0), (1200.0, -40.0), 0.05, 1e-5, p0=1e5),
    "tait_two_rarefactions": lambda: _tait((1000.0, -50.0), (1010.0, 60.0), 0.05, 1e-5),
}


@pytest.fixture(params=sorted(CASES))
def case(request) -> Case:
    return CASES[request.param]()


def _sample_at_speeds(case: Case, speeds) -> dict[str, np.ndarray]:
    return case.solver.sample(case.x0 + np.asarray(speeds, dtype=float) * case.t, case.t, case.x0)


def _waves(case: Case):
    """(side, kind, head, tail) for both acoustic waves."""
    star, speeds = case.solver.star, case.solver.wave_speeds()
    return [
        ("left", star.left_wave, speeds["left_head"], speeds["left_tail"]),
        ("right", star.right_wave, speeds["right_head"], speeds["right_tail"]),
    ]


def _velocity_scale(case: Case) -> float:
    c_left = sound_speed(case.solver, case.left.density, case.left.pressure)
    c_right = sound_speed(case.solver, case.right.density, case.right.pressure)
    return abs(case.left.velocity) + abs(case.right.velocity) + c_left + c_right


def _scales(case: Case) -> dict[str, float]:
    """Natural magnitudes of density, velocity and pressure changes (pressure: rho c^2)."""
    rho = max(case.left.density, case.right.density)
    c = max(sound_speed(case.solver, s.density, s.pressure) for s in (case.left, case.right))
    return {"density": rho, "velocity": _velocity_scale(case), "pressure": rho * c**2}


def _velocity_change(case: Case, state: RiemannState, p_star: float) -> float:
    """Toro's f_K(p*), written out independently for each EOS."""
    solver, gamma = case.solver, case.solver.gamma
    c = sound_speed(solver, state.density, state.pressure)
    if isinstance(solver, TaitRiemann):
        rho_star = solver.rho0 * ((p_star - solver.p0) * gamma / (solver.rho0 * solver.c0**2) + 1.0) ** (1 / gamma)
        if p_star > state.pressure:
            return np.sqrt((p_star - state.pressure) * (rho_star - state.density) / (rho_star * state.density))
        return 2.0 / (gamma - 1.0) * (sound_speed(solver, rho_star, p_star) - c)
    pbar_star, pbar = p_star + solver.pc, state.pressure + solver.pc
    if p_star > state.pressure:
        a, b = 2.0 / ((gamma + 1.0) * state.density), (gamma - 1.0) / (gamma + 1.0) * pbar
        return (p_star - state.pressure) * np.sqrt(a / (pbar_star + b))
    return 2.0 * c / (gamma - 1.0) * ((pbar_star / pbar) ** ((gamma - 1.0) / (2.0 * gamma)) - 1.0)


# --- Toro's tables ------------------------------------------------------------

TORO_TABLE_4_3 = {
    # p*, u*, rho*_L, rho*_R as Toro prints them. Test 5 starts from rounded
    # outputs of tests 3 and 4 and Toro's solver stops at a 1e-6 relative
    # change (TOLPRE), so its last digit is only good to ~1e-5 relative.
    "toro1_sod": ("0.30313", "0.92745", "0.42632", "0.26557"),
    "toro2_123": ("0.00189", "0.00000", "0.02185", "0.02185"),
    "toro3": ("460.894", "19.5975", "0.57506", "5.99924"),
    "toro4": ("46.0950", "-6.19633", "5.99242", "0.57511"),
    "toro5": ("1691.64", "8.68975", "14.2823", "31.0426"),
}


TORO_RTOL = {"toro5": 1e-5}


def _agrees_with_printed(value: float, printed: str, rtol: float) -> bool:
    """Within one unit of the last printed digit (Toro rounds, sometimes truncates), plus rtol."""
    decimals = len(printed.split(".")[1])
    return abs(value - float(printed)) <= 10.0**-decimals * (1.0 + 1e-9) + rtol * abs(float(printed))


@pytest.mark.parametrize("name", sorted(TORO_TABLE_4_3))
def test_star_state_matches_toro_table(name):
    star = CASES[name]().solver.star
    computed = (star.pressure, star.velocity, star.density_left, star.density_right)
    for value, printed in zip(computed, TORO_TABLE_4_3[name], strict=True):
        assert _agrees_with_printed(value, printed, TORO_RTOL.get(name, 0.0)), (name, value, printed)


def test_sod_wave_pattern():
    star = CASES["toro1_sod"]().solver.star
    assert (star.left_wave, star.right_wave) == ("rarefaction", "shock")


# --- physics on every case ----------------------------------------------------


def test_star_state_lies_on_both_wave_curves(case):
    star = case.solver.star
    u_from_left = case.left.velocity - _velocity_change(case, case.left, star.pressure)
    u_from_right = case.right.velocity + _velocity_change(case, case.right, star.pressure)
    tolerance = 1e-10 * _velocity_scale(case)
    assert abs(u_from_left - star.velocity) <= tolerance
    assert abs(u_from_right - star.velocity) <= tolerance


def test_rankine_hugoniot_across_shocks(case):
    shocks = [(head, side) for side, kind, head, _ in _waves(case) if kind == "shock"]
    if not shocks:
        pytest.skip("no shock in this problem")
    for speed, side in shocks:
        offset = 1e-6 * _velocity_scale(case)
        behind, ahead = (speed + offset, speed - offset) if side == "left" else (speed - offset, speed + offset)
        sol = _sample_at_speeds(case, [behind, ahead])
        rho, p, w = sol["density"], sol["pressure"], sol["velocity"] - speed
        fluxes = [rho * w, rho * w**2 + p]
        if isinstance(case.solver, StiffenedGasRiemann):
            fluxes.append(rho * w * (sol["internal_energy"] + p / rho + 0.5 * w**2))
        for flux in fluxes:
            assert flux[0] == pytest.approx(flux[1], rel=JUMP_RTOL, abs=0.0)
        assert rho[0] > rho[1], "a compressive shock raises the density"


def test_riemann_invariants_constant_across_fans(case):
    fans = [(side, head, tail) for side, kind, head, tail in _waves(case) if kind == "rarefaction"]
    if not fans:
        pytest.skip("no rarefaction in this problem")
    solver, gamma = case.solver, case.solver.gamma
    for side, head, tail in fans:
        outer = case.left if side == "left" else case.right
        sign = 1.0 if side == "left" else -1.0  # left fan: u + 2c/(g-1); right fan: u - 2c/(g-1)
        speeds = np.linspace(head, tail, 9)[1:-1]
        sol = _sample_at_speeds(case, speeds)
        c = sound_speed(solver, sol["density"], sol["pressure"])
        c_outer = sound_speed(solver, outer.density, outer.pressure)
        invariant = sol["velocity"] + sign * 2.0 * c / (gamma - 1.0)
        scale = _velocity_scale(case)
        expected = outer.velocity + sign * 2.0 * c_outer / (gamma - 1.0)
        np.testing.assert_allclose(invariant, expected, rtol=0, atol=JUMP_RTOL * scale)
        # x/t is the characteristic u - c (left) or u + c (right) inside the fan.
        np.testing.assert_allclose(sol["velocity"] - sign * c, speeds, rtol=0, atol=JUMP_RTOL * scale)
        if isinstance(solver, StiffenedGasRiemann):
            entropy = (sol["pressure"] + solver.pc) / sol["density"] ** gamma
            np.testing.assert_allclose(entropy, (outer.pressure + solver.pc) / outer.density**gamma, rtol=JUMP_RTOL)
        else:
            pressure_scale = _scales(case)["pressure"]
            np.testing.assert_allclose(
                sol["pressure"], tait_pressure(solver, sol["density"]), rtol=0, atol=JUMP_RTOL * pressure_scale
            )


def test_solution_continuous_at_fan_edges(case):
    edges = [edge for _, kind, head, tail in _waves(case) if kind == "rarefaction" for edge in (head, tail)]
    if not edges:
        pytest.skip("no rarefaction in this problem")
    offset = 1e-9 * _velocity_scale(case)
    for edge in edges:
        sol = _sample_at_speeds(case, [edge - offset, edge + offset])
        for key, scale in _scales(case).items():
            values = sol[key]
            assert abs(values[1] - values[0]) <= 1e-6 * scale, (edge, key, values)


def test_sample_at_time_zero_is_initial_data(case):
    x = case.x0 + np.array([-0.3, -1e-12, 0.0, 1e-12, 0.3]) * case.x0
    sol = case.solver.sample(x, 0.0, case.x0)
    for key, scale in _scales(case).items():
        expected = [getattr(case.left if xi <= case.x0 else case.right, key) for xi in x]
        np.testing.assert_allclose(sol[key], expected, rtol=0, atol=1e-14 * scale)


def test_far_field_is_undisturbed(case):
    speeds = case.solver.wave_speeds()
    sol = _sample_at_speeds(case, [speeds["left_head"] * 1.01 - 1.0, speeds["right_head"] * 1.01 + 1.0])
    for key, scale in _scales(case).items():
        expected = [getattr(case.left, key), getattr(case.right, key)]
        np.testing.assert_allclose(sol[key], expected, rtol=0, atol=1e-14 * scale)


def test_mirrored_problem_gives_mirrored_solution(case):
    solver = case.solver
    if isinstance(solver, TaitRiemann):
        mirror = TaitRiemann(
            case.right.density, -case.right.velocity, case.left.density, -case.left.velocity,
            solver.rho0, solver.c0, solver.gamma, solver.p0,
        )
    else:
        mirrored_left = RiemannState(case.right.density, -case.right.velocity, case.right.pressure)
        mirrored_right = RiemannState(case.left.density, -case.left.velocity, case.left.pressure)
        mirror = StiffenedGasRiemann(mirrored_left, mirrored_right, solver.gamma, solver.pc)
    speeds = solver.wave_speeds()
    xi = np.random.default_rng(7).uniform(1.2 * speeds["left_head"], 1.2 * speeds["right_head"], 400)
    x = case.x0 + xi * case.t
    sol = solver.sample(x, case.t, case.x0)
    mirrored = mirror.sample(2.0 * case.x0 - x, case.t, case.x0)
    scales = _scales(case)
    np.testing.assert_allclose(sol["density"], mirrored["density"], rtol=0, atol=JUMP_RTOL * scales["density"])
    np.testing.assert_allclose(sol["pressure"], mirrored["pressure"], rtol=0, atol=JUMP_RTOL * scales["pressure"])
    np.testing.assert_allclose(sol["velocity"], -mirrored["velocity"], rtol=0, atol=JUMP_RTOL * scales["velocity"])


# --- the paper's problems -----------------------------------------------------


def test_tait_r1_star_state():
    case = CASES["R1"]()
    star = case.solver.star
    assert (star.left_wave, star.right_wave) == ("rarefaction", "shock")
    assert case.right.pressure == 0.0
    assert case.right.pressure < star.pressure < case.left.pressure
    assert star.density_left == pytest.approx(star.density_right, rel=1e-14)
    assert case.right.density < star.density_left < case.left.density
    assert tait_pressure(case.solver, star.density_left) == pytest.approx(star.pressure, rel=1e-12)
    assert case.solver.density_of_pressure(star.pressure) == pytest.approx(star.density_left, rel=1e-14)
    assert star.velocity > 0.0, "the dense left column pushes fluid to the right"


def test_tait_r1_waves_stay_in_domain():
    case = CASES["R1"]()
    speeds = case.solver.wave_speeds()
    assert 0.0 < case.x0 + speeds["left_head"] * case.t
    assert case.x0 + speeds["right_head"] * case.t < 0.1


def test_stiffened_r2_wave_pattern_and_contact():
    case = CASES["R2"]()
    solver, star = case.solver, case.solver.star
    assert (star.left_wave, star.right_wave) == ("rarefaction", "shock")
    speeds = solver.wave_speeds()
    assert speeds["left_tail"] < speeds["contact"] == star.velocity < speeds["right_head"]
    assert 0.0 < case.x0 + speeds["left_head"] * case.t and case.x0 + speeds["right_head"] * case.t < 1.0
    offset = 1e-9 * _velocity_scale(case)
    sol = _sample_at_speeds(case, [star.velocity - offset, star.velocity + offset])
    assert sol["pressure"][0] == sol["pressure"][1] == pytest.approx(star.pressure, rel=1e-15)
    assert sol["velocity"][0] == sol["velocity"][1] == star.velocity
    assert (sol["density"][0], sol["density"][1]) == (star.density_left, star.density_right)
    assert star.density_left != pytest.approx(star.density_right, rel=1e-3), "a genuine contact"


# --- robustness and failure modes ---------------------------------------------


@pytest.mark.parametrize("ratio", [1e-5, 1e-3, 0.5, 2.0, 1e3, 1e5])
@pytest.mark.parametrize("du", [-1.0, 0.0, 3.0])
def test_stiffened_newton_converges_for_large_pressure_ratios(ratio, du):
    case = _stiffened((1.0, 0.0, 1.0), (0.5, du, ratio), 1.4, 0.0, 0.5, 0.1)
    test_star_state_lies_on_both_wave_curves(case)


def test_stiffened_newton_converges_for_hypersonic_collision():
    # p*/p_K ~ 1e8: a start from the two-rarefaction formula would lie ~45 decades too high.
    case = _stiffened((700.0, 44.0, 4.3e-3), (190.0, -58.0, 1.8e-3), 1.13, 0.0, 0.5, 0.1)
    assert (case.solver.star.left_wave, case.solver.star.right_wave) == ("shock", "shock")
    assert case.solver.star.pressure > 1e8 * case.left.pressure
    test_star_state_lies_on_both_wave_curves(case)


@pytest.mark.parametrize("density_ratio", [1.1, 1.5, 2.0, 1 / 1.1, 0.5])
@pytest.mark.parametrize("du", [-100.0, 0.0, 100.0])
def test_tait_newton_converges_for_density_ratios(density_ratio, du):
    case = _tait((1000.0 * density_ratio, 0.0), (1000.0, du), 0.05, 1e-5)
    test_star_state_lies_on_both_wave_curves(case)


def test_tait_vacuum_raises():
    # 2 (c_L + c_R)/(gamma - 1) = 977 m/s for water at rest density.
    with pytest.raises(ValueError, match="vacuum"):
        TaitRiemann(1000.0, -500.0, 1000.0, 500.0, 1000.0, 1466.0, 7.0)


def test_stiffened_vacuum_raises():
    with pytest.raises(ValueError, match="vacuum"):
        StiffenedGasRiemann(RiemannState(1.0, -10.0, 0.4), RiemannState(1.0, 10.0, 0.4), 1.4)


@pytest.mark.parametrize(
    "left",
    [RiemannState(-1.0, 0.0, 1.0), RiemannState(1.0, 0.0, -3e8)],
    ids=["negative_density", "pressure_below_minus_pc"],
)
def test_stiffened_rejects_inadmissible_states(left):
    with pytest.raises(ValueError):
        StiffenedGasRiemann(left, RiemannState(1.0, 0.0, 1.0), 7.15, 3e8)


def test_negative_time_rejected():
    with pytest.raises(ValueError, match="time"):
        CASES["R1"]().solver.sample(np.array([0.05]), -1.0, 0.05)
