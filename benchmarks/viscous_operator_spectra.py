"""How stiff each viscous operator is on the lattices and the disordered layouts, against what the h^2 step bound
allows.

    python benchmarks/viscous_operator_spectra.py [--betas 2.0 1.5] [--spacing 0.05] [--real-parts]

For each layout (the periodic Taylor-Green lattice at dx = 1/50, and the unit disc of
tests/cases/free_edge_disc.toml, random or Delaunay particles at --spacing, whose free edge has one-sided
neighbourhoods) and kernel width, this prints the largest eigenvalue magnitude, per unit kinematic viscosity and in
units of 1 / h^2 (h the smallest smoothing length), of: the Hessian operator on every particle's quartic fit; the
Hessian operator as the integrator builds it, on the quadratic fit where the quartic's weights pass
QUARTIC_STIFFNESS_LIMIT (the share of such particles beside it); and the eq. 9 and `corrected` operators. The h^2
bound (time.viscous_cfl = 0.125, ssprk3) keeps a step stable up to 2.51 / 0.125 = 20.1 / h^2; on a fixed geometry
the Hessian operator also gets a bound of its own (Integrator.operator_viscous_step), a moving one relies on the
h^2 bound. --real-parts adds each operator's largest real part (dense eigenvalues: above zero the operator alone
amplifies that mode, at the rate nu times it) with the share of that mode within two spacings of the disc's edge.
"""
from __future__ import annotations

import argparse

import numpy as np

from sphale_cli.assemble import assemble
from sphale_cli.case import load_case
from sphale_cli.numerics.integrate import SSPRK3, real_axis_limit
from sphale_cli.numerics.mls import apply_operators, build_operators
from sphale_cli.numerics.viscous import (QUARTIC_STIFFNESS_LIMIT, gradient_correction, hessian_operator,
                                         largest_eigenvalue_magnitude, stress_divergence_norms, viscous_rates)

DISC = "tests/cases/free_edge_disc.toml"
ITERATIONS = 200


def hessian_operator_of(geometry, weights):
    """The Hessian operator on the fluid alone (the layouts here have no walls)."""
    return hessian_operator(geometry.start, geometry.index, weights, np.zeros(0, dtype=np.int64), np.zeros(0), 2)


def pair_operator(geometry, V, corrected):
    """eq. 9 (or its corrected form) per unit kinematic viscosity at unit density, as viscous_rates forms it."""
    n = V.size
    correction = (gradient_correction(geometry.start, geometry.index, geometry.disp, geometry.dist, geometry.gradw,
                                      V) if corrected else np.zeros((0, 2, 2)))
    out = np.zeros((n, 3))

    def apply(field):
        prim = np.column_stack([np.ones(n), field])
        grad, _ = apply_operators(geometry.start, geometry.index, geometry.grad_w, geometry.hess_w, prim, False)
        viscous_rates(geometry.start, geometry.index, geometry.disp, geometry.dist, geometry.gradw, V, prim, grad,
                      1.0, False, correction, out)
        return out[:, 1:3] / V[:, None]
    return apply


def largest_real_part(apply, n, near_edge):
    columns = []
    for column in range(2 * n):
        field = np.zeros((n, 2))
        field[column // 2, column % 2] = 1.0
        columns.append(apply(field).ravel().copy())
    values, vectors = np.linalg.eig(np.array(columns).T)
    top = int(np.argmax(values.real))
    share = (np.abs(vectors[:, top]).reshape(n, 2) ** 2).sum(axis=1)
    return float(values[top].real), float(share[near_edge].sum() / share.sum())


def layouts(spacing: float, beta: float):
    support = [f"scheme.beta={beta}", f"scheme.mls_support={min(3.0, 2.0 * beta)}"]
    yield "lattice (periodic)", load_case("cases/taylor_green_re10.toml", support + ["particles.spacing=0.02"])
    for layout in ("random", "delaunay"):
        geometry = [f'particles.layout="{layout}"', f"particles.spacing={spacing}"]
        viscous = ["fluid.viscosity=0.1", 'scheme.viscous_operator="hessian"']
        yield f"{layout} disc", load_case(DISC, support + geometry + viscous)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--betas", type=float, nargs="+", default=[2.0, 1.5])
    parser.add_argument("--spacing", type=float, default=0.05)
    parser.add_argument("--real-parts", action="store_true")
    args = parser.parse_args()
    allowed = real_axis_limit(SSPRK3) / 0.125
    print(f"the h^2 bound at viscous_cfl 0.125 (ssprk3) is stable up to {allowed:.1f} / h^2")
    for beta in args.betas:
        for name, case in layouts(args.spacing, beta):
            sim = assemble(case)
            geometry = sim.integrator.fixed_geometry
            n = sim.n_particles
            h2 = float(geometry.h[:n].min()) ** 2
            _, quartic, ok = build_operators(geometry.start, geometry.disp, geometry.kern, geometry.self_kern,
                                             geometry.h, 4)
            stiff = ~ok | (stress_divergence_norms(geometry.start, quartic, 2) * geometry.h[:n] ** 2
                           > QUARTIC_STIFFNESS_LIMIT)
            operators = {
                "hessian, quartic everywhere": hessian_operator_of(geometry, quartic),
                f"hessian as built ({stiff.mean():.1%} quadratic)": hessian_operator_of(geometry,
                                                                                      geometry.viscous_hess_w),
                "paper (eq. 9)": pair_operator(geometry, sim.initial.V, False),
                "corrected": pair_operator(geometry, sim.initial.V, True),
            }
            radius_from_centre = np.linalg.norm(sim.initial.x, axis=1)
            near_edge = radius_from_centre.max() - radius_from_centre < 2.0 * args.spacing
            print(f"beta {beta}, {name}, {n} particles:", flush=True)
            for label, apply in operators.items():
                radius = largest_eigenvalue_magnitude(apply, n, 2, ITERATIONS)
                line = f"  {label:38} |lambda| up to {radius * h2:9.2f} / h^2"
                if args.real_parts and "disc" in name:
                    real, share = largest_real_part(apply, n, near_edge)
                    line += f", real part up to {real * h2:+.3f} / h^2 ({share:.0%} of that mode at the edge)"
                print(line, flush=True)


if __name__ == "__main__":
    main()
