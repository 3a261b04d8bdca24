"""How long a step the viscous Hessian operator allows, against the kernel width: its Laplacian's Fourier symbol on
the lattice, the integrator's own bound from the operator, and how Taylor-Green Re 10 fares at each
`time.viscous_cfl`.

    python benchmarks/viscous_step_limit.py [--betas 2.0 1.75 1.5] [--spacing 0.02] [--end 0.1]
                                            [--viscous-cfls 0.5 0.4 0.3 0.25 0.2 0.15 0.1] [--h-squared-only]

`time.viscous_cfl` caps the step at viscous_cfl h^2 rho / mu with h = beta dx, calibrated at the paper's beta = 2.
The operator's own limit is set by its largest eigenvalue, which on a periodic lattice is the largest magnitude of
its symbol sum_j a_j (exp(i k . r_j) - 1) over the wave numbers k (a_j the Laplacian's MLS weights, the xx and yy
rows of the quartic fit). For each beta this prints that magnitude and the symbol's largest real part (above zero:
the operator alone amplifies those modes) in units of 1/dx^2, the step bound the integrator takes from the whole
operator (lap + grad div; Integrator.operator_viscous_step), and then steps cases/taylor_green_re10.toml (the
shipped integrator, ssprk43) at each viscous_cfl to t* = end, with the MLS support capped at the kernel's, and
says how it ended: stable; energy grew (it reached the end with more kinetic energy than it started with);
step collapsed (the growing speeds shrank the step until the run needed more than 3,000 steps); or stopped (the
admissibility check stopped it). Beside it, the kinetic energy over its start: the exact decay to t* = 0.1 leaves
0.206. --h-squared-only drops the operator's bound, as before it: the step is then viscous_cfl h^2 rho / mu alone.
"""
from __future__ import annotations

import argparse

import numpy as np

from sphale_cli.assemble import assemble
from sphale_cli.case import load_case
from sphale_cli.numerics.integrate import Instability

CASE = "cases/taylor_green_re10.toml"
MAX_STEPS = 3000  # a run that needs more has a collapsing step: its energy grows


def overrides(beta: float, spacing: float) -> list[str]:
    support = min(3.0, 2.0 * beta)  # the case's MLS support, or the kernel's where that is narrower
    return [f"scheme.beta={beta}", f"scheme.mls_support={support}", f"particles.spacing={spacing}"]


def operator_figures(beta: float, spacing: float, samples: int = 65) -> tuple[float, float, float]:
    """Largest |symbol| and largest real part of the viscous Laplacian's symbol at one particle, times dx^2, and
    the integrator's bound from the whole operator over dx^2 (dt <= that dx^2 rho / mu)."""
    integrator = assemble(load_case(CASE, overrides(beta, spacing))).integrator
    geometry = integrator.fixed_geometry
    particle = geometry.start.size // 2
    entries = slice(geometry.start[particle], geometry.start[particle + 1])
    weights = geometry.viscous_hess_w[entries, 0] + geometry.viscous_hess_w[entries, 2]
    offsets = geometry.disp[entries]
    k = np.linspace(-np.pi / spacing, np.pi / spacing, samples)
    kx, ky = np.meshgrid(k, k)
    phase = kx[..., None] * offsets[:, 0] + ky[..., None] * offsets[:, 1]
    symbol = (weights * (np.exp(1j * phase) - 1.0)).sum(axis=-1) * spacing ** 2
    return float(np.abs(symbol).max()), float(symbol.real.max()), integrator.operator_viscous_step / spacing ** 2


def run(beta: float, spacing: float, viscous_cfl: float, end: float, h_squared_only: bool
        ) -> tuple[str, int, float, float]:
    case = load_case(CASE, overrides(beta, spacing) + [f"time.viscous_cfl={viscous_cfl}"])
    sim = assemble(case)
    integrator, state = sim.integrator, sim.initial
    if h_squared_only:
        integrator.operator_viscous_step = 0.0
    integrator.energy_guard = None  # the sweep shows how far the energy grows, which the guard would stop
    energy0 = float((state.VU[:, 1:] ** 2 / state.VU[:, :1]).sum())
    t, steps, status = 0.0, 0, "stable"
    try:
        while t < end and steps < MAX_STEPS:
            dt = min(integrator.stable_dt(state, case.time.cfl, case.time.viscous_cfl), end - t)
            state, _ = integrator.step(state, dt)
            t += dt
            steps += 1
    except Instability:
        status = "stopped"
    energy = float((state.VU[:, 1:] ** 2 / state.VU[:, :1]).sum()) / energy0
    if status == "stable" and t < end:
        status = "step collapsed"
    elif status == "stable" and energy > 1.0:
        status = "energy grew"  # a decaying vortex gains none
    return status, steps, t, energy


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--betas", type=float, nargs="+", default=[2.0, 1.75, 1.5])
    parser.add_argument("--spacing", type=float, default=0.02)
    parser.add_argument("--end", type=float, default=0.1)
    parser.add_argument("--viscous-cfls", type=float, nargs="+", default=[0.5, 0.4, 0.3, 0.25, 0.2, 0.15, 0.1])
    parser.add_argument("--h-squared-only", action="store_true", help="without the operator's own step bound")
    args = parser.parse_args()
    for beta in args.betas:
        largest, rising, bound = operator_figures(beta, args.spacing)
        print(f"beta {beta}: |symbol| up to {largest:.3f} / dx^2, real part up to {rising:+.3f} / dx^2; forward Euler "
              f"stable to dt = {2.0 / largest:.3f} dx^2 / nu; the integrator's bound from the operator: "
              + ("not applied" if args.h_squared_only else f"dt <= {bound:.3f} dx^2 / nu"), flush=True)
        for viscous_cfl in args.viscous_cfls:
            status, steps, t, energy = run(beta, args.spacing, viscous_cfl, args.end, args.h_squared_only)
            step = viscous_cfl * beta ** 2
            print(f"  viscous_cfl {viscous_cfl:<5} (h^2 bound: dt <= {step:.3f} dx^2 / nu): {status:14} "
                  f"{steps:>5} steps to t* = {t:.4f}, kinetic energy x{energy:.4g}", flush=True)


if __name__ == "__main__":
    main()
