"""Reduced-rank extrapolation toward a steady state: exact on a linear iteration with k modes, an affine
combination (mass kept), the stops it obeys, and on a Couette start-up the same steady profile in far fewer
steps."""
import json

import numpy as np
import pytest

from sphale_cli.assemble import assemble
from sphale_cli.case import CaseError, load_case
from sphale_cli.steady import SteadyExtrapolator, reduced_rank_extrapolation


def linear_iterates(k, count, size=40, seed=3):
    """x_{n+1} = A x_n + b with A symmetric, its spectrum k distinct values in (0, 1): the error x_n - x*
    lies in k eigenvectors, so k + 2 iterates determine x*."""
    rng = np.random.default_rng(seed)
    q, _ = np.linalg.qr(rng.normal(size=(size, size)))
    eigen = np.repeat(np.linspace(0.3, 0.95, k), -(-size // k))[:size]
    a = (q * eigen) @ q.T
    b = rng.normal(size=size)
    fixed = np.linalg.solve(np.eye(size) - a, b)
    x = [rng.normal(size=size)]
    for _ in range(count - 1):
        x.append(a @ x[-1] + b)
    return np.array(x), fixed


@pytest.mark.parametrize("k", [1, 3, 6])
def test_rre_of_k_plus_two_iterates_is_the_fixed_point_of_a_linear_iteration_with_k_modes(k):
    x, fixed = linear_iterates(k, k + 2)
    gamma = reduced_rank_extrapolation(x)
    assert gamma.sum() == pytest.approx(1.0, abs=64 * np.finfo(float).eps * np.abs(gamma).sum())
    limit = gamma @ x[:-1]
    assert np.abs(limit - fixed).max() < 1e-9 * np.abs(fixed).max()
    assert np.abs(x[-1] - fixed).max() > 1e-2 * np.abs(fixed).max()  # the iterates themselves are far off


def test_the_extrapolator_samples_after_start_and_keeps_the_samples_total_mass():
    rank, n = 2, 30
    x, _ = linear_iterates(rank, rank + 3, size=2 * n)
    V = np.full(n, 0.5)
    mass = np.linspace(1.0, 2.0, n)
    states = [np.column_stack([mass * (1.0 + 0.01 * s), row.reshape(n, 2)]) for s, row in enumerate(x)]
    extrapolator = SteadyExtrapolator(rank=rank, start=1.0, stop_rate=1e-9, dim=2)
    assert extrapolator.offer(0.5, states[0], V, rate=1.0) is None  # before start: not sampled
    results = [extrapolator.offer(1.0 + s, states[s + 1], V, rate=1.0 - 0.1 * s) for s in range(rank + 2)]
    assert all(r is None for r in results[:-1]) and results[-1] is not None
    gamma = extrapolator.last_coefficients
    assert gamma.size == rank + 1
    assert gamma.sum() == pytest.approx(1.0, abs=64 * np.finfo(float).eps * np.abs(gamma).sum())
    expected_mass = sum(g * states[s + 1][:, 0].sum() for s, g in enumerate(gamma))
    assert results[-1][:, 0].sum() == pytest.approx(expected_mass, rel=1e-14)
    assert extrapolator.accepted == 1


def test_the_extrapolator_stops_near_the_tolerance_and_after_a_jump_that_did_not_help():
    V = np.ones(4)
    state = np.ones((4, 3))
    near = SteadyExtrapolator(rank=1, start=0.0, stop_rate=1e-4, dim=2)
    assert near.offer(1.0, state, V, rate=5e-5) is None
    assert not near.active and "within reach" in near.stop_reason
    x, _ = linear_iterates(1, 3, size=8)
    states = [np.column_stack([np.ones(4), row.reshape(4, 2)]) for row in x]
    unhelpful = SteadyExtrapolator(rank=1, start=0.0, stop_rate=1e-9, dim=2)
    for s in range(3):
        jumped = unhelpful.offer(float(s), states[s], V, rate=1e-2)
    assert jumped is not None and unhelpful.active
    assert unhelpful.offer(3.0, jumped, V, rate=2e-2) is None
    assert not unhelpful.active and "did not lower" in unhelpful.stop_reason


def test_acceleration_without_a_steady_tolerance_is_an_error_naming_both_fields():
    with pytest.raises(CaseError, match="time.steady_acceleration.kind = 'rre' needs time.steady_tolerance"):
        load_case("cases/ci/taylor_green_re100_dx50.toml", ['time.steady_acceleration = { kind = "rre" }'])


def test_couette_reaches_its_linear_steady_profile_in_fewer_than_half_the_steps(tmp_path, plain_couette,
                                                                              couette_steady):
    """Couette Re 10 (nu = 0.1, L = 1): the start-up's modes decay at n^2 nu pi^2 / L^2 >= 0.987 /s. A state
    whose velocity changes at the tolerance's rate r (1e-6 /s, relative) is about r / 0.987 of the plate speed
    from the steady profile u = y, whichever way it got there. Measured: plain 4,123 steps (t = 15.0 s),
    L-inf 2.3e-7; rank 2 from t = 2 s on window averages: one jump, 1,923 steps."""
    plain, plain_fields = plain_couette
    fast, fields = couette_steady(tmp_path, "rre", 'time.steady_acceleration = { kind = "rre", rank = 2, start = 2.0 }')
    bound = 1e-6 / 0.987
    for f in (plain_fields, fields):
        assert np.abs(f["velocity"][:, 0] - f["position"][:, 1]).max() < bound
    assert fast.summary["steps"] < 0.5 * plain.summary["steps"], (fast.summary["steps"], plain.summary["steps"])
    acceleration = fast.summary["steady_acceleration"]
    assert acceleration["extrapolations"] >= 1 and acceleration["rejected"] == 0
    events = [json.loads(line)["event"] for line in (fast.run_dir / "log.jsonl").open() if '"event"' in line]
    assert "extrapolated" in events and events.index("extrapolated") < events.index("steady")
    assert plain.summary["steady_acceleration"] is None


def test_an_extrapolated_state_the_eos_does_not_admit_is_refused_and_logged(tmp_path):
    from sphale_cli.driver import _extrapolate
    from sphale_cli.io import RunLog

    sim = assemble(load_case("cases/ci/couette_re10.toml"))
    state = sim.initial
    x, _ = linear_iterates(1, 3, size=2 * state.V.size)
    extrapolator = SteadyExtrapolator(rank=1, start=0.0, stop_rate=1e-9, dim=2)
    log = RunLog(tmp_path / "log.jsonl")
    for s in range(3):
        VU = state.VU.copy()
        VU[:, 1:3] = x[s].reshape(-1, 2) * state.V[:, None]
        VU[0, 0] = state.VU[0, 0] * (1.0 - 0.9 * s)  # the density of particle 0 falls through zero in the limit
        kept = _extrapolate(extrapolator, sim.integrator, state, VU, float(s), 1e-2, s, log)
    log.close()
    assert kept is None
    assert extrapolator.accepted == 0 and extrapolator.rejected == 1 and extrapolator.active
    record = json.loads((tmp_path / "log.jsonl").read_text().splitlines()[-1])
    assert record["event"] == "extrapolation_rejected" and record["particle"] == 0, record
