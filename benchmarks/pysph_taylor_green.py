"""PySPH's Taylor-Green example (EDAC scheme) as a work-precision ladder to overlay on sphale's.

    python benchmarks/pysph_taylor_green.py [--nx 25 50 100] [--re 100] [--tf 1]
        [--venv /tmp/pysph-venv] [--csv benchmarks/results/pysph_edac_taylor_green.csv]
        [--reference pysph|decay] [--wall process|solve] [--keep DIR]

    sphale convergence cases/ci/taylor_green_re100_dx50.toml --vary particles.spacing=0.04,0.02,0.01
        --metric kinetic_energy.final --against benchmarks/results/pysph_edac_taylor_green.csv

PySPH is never a dependency of sphale. This script only uses the standard library:
it creates (or reuses) a throwaway virtual environment outside the repository, pip-
installs PySPH there (`pysph cython numpy mako matplotlib`; PySPH 1.0b2 has no wheel
on PyPI for CPython 3.11 and is built from source with gcc: 3 to 5 minutes) and drives
PySPH through subprocesses in that environment. Every PySPH command runs on one core
(`--no-openmp`, OMP_NUM_THREADS=1).

What it measures, in order:
1. installation: wall seconds to create the environment and pip-install into it
   (0 when a working environment is reused; whether PySPH was built from source or
   taken from pip's wheel cache is printed);
2. kernel compilation: PySPH generates and compiles its Cython kernels at first use
   and caches them under ~/.pysph (and ~/.compyle). The subprocesses get
   HOME=<venv>/home so that cache belongs to the throwaway environment; it is emptied
   first (unless --keep-kernel-cache) and a tiny warm-up run (--nx 10 --tf 0.01) is
   made twice: compile seconds = cold warm-up wall - warm warm-up wall. The compiled
   kernels do not depend on nx, so the timed runs below load them from the cache; the
   script checks that no new kernel was compiled during a timed run and says so if one
   was;
3. for each --nx: the wall clock of

       pysph run taylor_green --scheme edac --nx N --re RE --tf TF --no-openmp
           --pfreq 1000000 -d OUTDIR

   (the whole process: start-up, setup, solve and PySPH's post-processing, which
   writes results.npz and four PNG plots), and PySPH's own "Run took" (the solve
   alone). The CSV's wall_s is the process wall clock (--wall process, default) or
   the solve alone (--wall solve; sphale's ladder plots its solve seconds). The
   process's CPU time is printed beside it: a CPU time well under the wall time means
   other work was competing for the cores, and the script says so.

The error is the signed relative kinetic-energy error at the final time, as a fraction,
from PySPH's own post-processing (results.npz, keys t, ke, ke_ex, decay, ...):
  --reference pysph (default): ke / ke_ex - 1, where ke_ex = sum m |u_exact(x_i, t)|^2 / 2
      is the exact velocity field sampled at the particles' positions at time t;
  --reference decay: (ke / ke(0)) / exp(-16 pi^2 t / Re) - 1, the computed decay against
      the exact decay law, which is sphale's own Taylor-Green `kinetic_energy` figure
      (r / r_exact - 1). Both are printed; --reference picks the one written to the CSV.
The two differ because the particles move: the exact field sampled at the moved
positions is not the continuous exact energy (at nx = 50 by about 0.6 %).

Output: a table (nx, particles, steps, wall s, cpu s, solve s, both KE errors) and a CSV
with the columns label,n,wall_s,error (label "PySPH EDAC", n = particles, error signed;
`sphale convergence --against` takes its absolute value).

Measured on a 2-core machine (PySPH 1.0b2, Cython 3.3.2, numpy 2.4.6, gcc 12; Re 100,
t* = 1; the other core busy with other work throughout):

       nx  particles  wall s  solve s  ke/ke_ex - 1  decay law
       25        625     9.1      6.9       +1.70 %    +1.87 %
       50       2500    35.1     33.1       -5.44 %    -6.04 %
      100      10000   211.2    209.0       +2.05 %    +2.07 %

installation 281 s (PySPH built from source), kernel compilation 14-16 s.
"""
from __future__ import annotations

import argparse
import csv
import json
import math
import os
import re
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

LABEL = "PySPH EDAC"
PACKAGES = ["pysph", "cython", "numpy", "mako", "matplotlib"]
IMPORT_CHECK = "import pysph, compyle, cyarray, mako, Cython, numpy, matplotlib"
WARMUP_NX = 10
WARMUP_TF = 0.01
DEFAULT_CSV = Path(__file__).resolve().parent / "results" / "pysph_edac_taylor_green.csv"

READ_RESULTS = """
import json, sys
import numpy as np
d = np.load(sys.argv[1])
print(json.dumps({k: np.asarray(d[k]).tolist() for k in d.files}))
"""

VERSIONS = """
import json
from importlib import metadata
names = ["pysph", "compyle", "cyarray", "Cython", "numpy", "mako", "matplotlib"]
print(json.dumps({n: metadata.version(n) for n in names}))
"""


def bin_path(venv: Path, name: str) -> Path:
    return venv / "bin" / name


def pysph_env(venv: Path) -> dict:
    """Environment for the PySPH subprocesses: one thread, the kernel cache inside the venv."""
    env = dict(os.environ)
    env.pop("PYTHONPATH", None)
    env.pop("VIRTUAL_ENV", None)
    env["HOME"] = str(venv / "home")
    env["PATH"] = f"{venv / 'bin'}{os.pathsep}{env.get('PATH', '')}"
    env["MPLBACKEND"] = "Agg"
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        env[var] = "1"
    return env


def venv_works(venv: Path) -> bool:
    python = bin_path(venv, "python")
    if not python.exists() or not bin_path(venv, "pysph").exists():
        return False
    return subprocess.run([str(python), "-c", IMPORT_CHECK], capture_output=True,
                          env=pysph_env(venv)).returncode == 0


def install(venv: Path, interpreter: str, no_cache: bool, log: Path) -> dict:
    """Create or reuse the throwaway venv; returns {seconds, reused, built_from_source, versions}."""
    tick = time.perf_counter()
    reused = venv_works(venv)
    built = None
    if not reused:
        print(f"installing PySPH into {venv} (log: {log}) ...", flush=True)
        if venv.exists():
            if not (venv / "pyvenv.cfg").exists():
                sys.exit(f"{venv} exists and is not a virtual environment; pick another --venv")
            shutil.rmtree(venv)
        pip = [str(bin_path(venv, "python")), "-m", "pip", "install", "--disable-pip-version-check"]
        if no_cache:
            pip.append("--no-cache-dir")
        steps = [[interpreter, "-m", "venv", str(venv)],
                 pip + ["--upgrade", "pip", "setuptools", "wheel"],
                 pip + PACKAGES]
        with log.open("w") as out:
            for cmd in steps:
                out.write("$ " + " ".join(cmd) + "\n")
                out.flush()
                done = subprocess.run(cmd, stdout=out, stderr=subprocess.STDOUT)
                if done.returncode != 0:
                    sys.exit(f"failed ({done.returncode}): {' '.join(cmd)}; see {log}")
        built = "Building wheel for pysph" in log.read_text()
        if not venv_works(venv):
            sys.exit(f"PySPH installed into {venv} but does not import; see {log}")
    seconds = 0.0 if reused else time.perf_counter() - tick
    versions = json.loads(subprocess.run([str(bin_path(venv, "python")), "-c", VERSIONS], check=True,
                                         capture_output=True, text=True, env=pysph_env(venv)).stdout)
    return {"seconds": seconds, "reused": reused, "built_from_source": built, "versions": versions}


def kernel_caches(venv: Path) -> list[Path]:
    """Where PySPH (~/.pysph/source) and compyle (~/.compyle/source) keep compiled kernels."""
    return [venv / "home" / ".pysph", venv / "home" / ".compyle"]


def cached_kernels(venv: Path) -> set[str]:
    found = set()
    for root in kernel_caches(venv):
        if root.exists():
            found |= {str(p) for p in root.rglob("*.so") if "build" not in p.relative_to(root).parts}
    return found


def tg_command(venv: Path, nx: int, re_: float, tf: float, outdir: Path) -> list[str]:
    return [str(bin_path(venv, "pysph")), "run", "taylor_green", "--scheme", "edac", "--nx", str(nx),
            "--re", f"{re_:g}", "--tf", f"{tf:g}", "--no-openmp", "--pfreq", "1000000", "-d", str(outdir)]


def _took(pattern: str, text: str) -> float:
    match = re.search(pattern + r":\s*([0-9.eE+-]+)\s*secs", text)
    return float(match.group(1)) if match else math.nan


def run_pysph(venv: Path, nx: int, re_: float, tf: float, outdir: Path) -> dict:
    """One `pysph run taylor_green` in its own process; wall clock and PySPH's own timings and results."""
    cmd = tg_command(venv, nx, re_, tf, outdir)
    outdir.parent.mkdir(parents=True, exist_ok=True)
    before = cached_kernels(venv)
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    tick = time.perf_counter()
    done = subprocess.run(cmd, capture_output=True, text=True, env=pysph_env(venv), cwd=str(outdir.parent))
    wall = time.perf_counter() - tick
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - usage.ru_utime) + (after.ru_stime - usage.ru_stime)
    load = os.getloadavg()[0]
    text = done.stdout + done.stderr
    (outdir.parent / f"{outdir.name}.stdout").write_text(text)
    if done.returncode != 0:
        sys.exit(f"PySPH failed ({done.returncode}): {' '.join(cmd)}\n{text[-3000:]}")
    particles = re.search(r"nfluid\s*=\s*(\d+),\s*dt\s*=\s*([0-9.eE+-]+)", text)
    results = outdir / "results.npz"
    if not results.exists():
        sys.exit(f"PySPH wrote no {results}; its output:\n{text[-3000:]}")
    data = json.loads(subprocess.run([str(bin_path(venv, "python")), "-c", READ_RESULTS, str(results)],
                                     check=True, capture_output=True, text=True, env=pysph_env(venv)).stdout)
    n = int(particles.group(1)) if particles else None
    dt = float(particles.group(2)) if particles else math.nan
    t, ke, ke_ex = data["t"][-1], data["ke"][-1], data["ke_ex"][-1]
    decay_exact = math.exp(-16.0 * math.pi ** 2 * t / re_)
    return {"nx": nx, "n": n, "dt": dt, "steps": math.ceil(tf / dt * (1 - 1e-5)) if dt == dt else None,
            "wall_s": wall, "cpu_s": cpu, "load": load,
            "setup_s": _took("Setup took", text), "solve_s": _took("Run took", text),
            "t": t, "ke": ke, "ke_ex": ke_ex, "ke0": data["ke"][0],
            "error_pysph": ke / ke_ex - 1.0, "error_decay": (ke / data["ke"][0]) / decay_exact - 1.0,
            "compiled": sorted(cached_kernels(venv) - before), "command": cmd}


def warm_up(venv: Path, re_: float, work: Path, keep_cache: bool) -> dict:
    """Tiny runs that compile (cold) and then load (warm) the kernels; compile = cold - warm."""
    if not keep_cache:
        for root in kernel_caches(venv):
            if root.exists():
                shutil.rmtree(root)
    cold = run_pysph(venv, WARMUP_NX, re_, WARMUP_TF, work / "warmup_cold")
    warm = run_pysph(venv, WARMUP_NX, re_, WARMUP_TF, work / "warmup_warm")
    return {"cold_s": cold["wall_s"], "warm_s": warm["wall_s"],
            "compile_s": max(0.0, cold["wall_s"] - warm["wall_s"]),
            "kernels": len(cached_kernels(venv)), "compiled_when_cold": len(cold["compiled"]),
            "command": cold["command"]}


def write_csv(path: Path, rows: list[dict], reference: str, wall: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["label", "n", "wall_s", "error"])
        for r in rows:
            writer.writerow([LABEL, r["n"], f"{r['wall_s' if wall == 'process' else 'solve_s']:.3f}",
                             f"{r['error_' + reference]:.6e}"])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--nx", type=int, nargs="+", default=[25, 50, 100],
                        help="particles per side (default 25 50 100)")
    parser.add_argument("--re", type=float, default=100.0, help="Reynolds number (default 100)")
    parser.add_argument("--tf", type=float, default=1.0, help="final time t* (default 1)")
    parser.add_argument("--venv", type=Path, default=Path("/tmp/pysph-venv"),
                        help="throwaway virtual environment for PySPH, outside the repository "
                        "(default /tmp/pysph-venv)")
    parser.add_argument("--python", default=sys.executable,
                        help="interpreter that creates the venv (default: the one running this script)")
    parser.add_argument("--csv", type=Path, default=DEFAULT_CSV,
                        help="CSV to write (default benchmarks/results/pysph_edac_taylor_green.csv)")
    parser.add_argument("--reference", choices=["pysph", "decay"], default="pysph",
                        help="KE error written to the CSV: ke/ke_ex - 1 (pysph, default) "
                        "or against exp(-16 pi^2 t/Re) (decay)")
    parser.add_argument("--wall", choices=["process", "solve"], default="process",
                        help="wall_s in the CSV: whole PySPH process (default) or PySPH's solve alone")
    parser.add_argument("--keep", type=Path, default=None, help="keep PySPH's output directories here")
    parser.add_argument("--keep-kernel-cache", action="store_true",
                        help="do not empty the venv's kernel cache before the warm-up (compile time then ~0)")
    parser.add_argument("--pip-no-cache", action="store_true",
                        help="install with pip --no-cache-dir, so PySPH is built from source and timed as such")
    args = parser.parse_args()

    venv = args.venv.resolve()
    repo = Path(__file__).resolve().parent.parent
    if venv == repo or repo in venv.parents:
        sys.exit(f"--venv {venv} is inside the repository; PySPH must stay out of it")
    if args.keep:
        args.keep.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="pysph_tg_") as tmp:
        work = args.keep.resolve() if args.keep else Path(tmp)
        setup = install(venv, args.python, args.pip_no_cache, venv.with_name(venv.name + "-install.log"))
        how = ("reused" if setup["reused"] else
               "PySPH built from source" if setup["built_from_source"] else "PySPH from pip's wheel cache")
        print(f"installation: {setup['seconds']:.1f} s ({how}) in {venv}")
        print("versions: " + ", ".join(f"{k} {v}" for k, v in setup["versions"].items()))
        warm = warm_up(venv, args.re, work, args.keep_kernel_cache)
        print(f"kernel compilation: {warm['compile_s']:.1f} s (warm-up nx={WARMUP_NX} tf={WARMUP_TF:g}: "
              f"cold {warm['cold_s']:.1f} s, warm {warm['warm_s']:.1f} s; {warm['kernels']} kernel module(s) cached"
              f"{'; cache kept, so nothing was compiled' if args.keep_kernel_cache else ''})")
        print("timed runs exclude it: the kernels are compiled by the warm-up and loaded from the cache\n",
              flush=True)

        header = (f"{'nx':>5} {'particles':>9} {'steps':>6} {'wall s':>8} {'cpu s':>8} {'solve s':>8} "
                  f"{'KE err (ke/ke_ex-1)':>20} {'KE err (decay law)':>19}")
        print(header)
        rows = []
        for nx in args.nx:
            r = run_pysph(venv, nx, args.re, args.tf, work / f"nx{nx}")
            rows.append(r)
            print(f"{nx:>5} {r['n']:>9} {r['steps']:>6} {r['wall_s']:>8.1f} {r['cpu_s']:>8.1f} {r['solve_s']:>8.1f} "
                  f"{100 * r['error_pysph']:>+19.2f}% {100 * r['error_decay']:>+18.2f}%", flush=True)
            if r["cpu_s"] < 0.9 * r["wall_s"]:
                print(f"      note: cpu {r['cpu_s']:.1f} s < wall {r['wall_s']:.1f} s (1-min load {r['load']:.1f}): "
                      "other work competed for the cores; this wall time is inflated")
            if r["compiled"]:
                print(f"      note: this run compiled {len(r['compiled'])} new kernel module(s); "
                      "its wall time includes compilation")
            if abs(r["t"] - args.tf) > 1e-9:
                print(f"      note: PySPH's last output is at t = {r['t']}, not {args.tf}")
        write_csv(args.csv, rows, args.reference, args.wall)
        print("\nwall s: whole `pysph run` process (start-up, setup, solve, post-processing); "
              "cpu s: its user + system CPU time; solve s: PySPH's 'Run took'")
        print(f"wrote {args.csv} (error = {'ke/ke_ex - 1' if args.reference == 'pysph' else 'decay law'}, "
              f"wall_s = {args.wall})")
        print("command: " + " ".join(rows[-1]["command"][:-1] + ["OUTDIR"]))


if __name__ == "__main__":
    main()
