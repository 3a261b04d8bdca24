"""Case files: the shipped cases, the generated reference, overrides and error messages."""
from __future__ import annotations

import subprocess
import sys
import tomllib
from pathlib import Path
from typing import Annotated, Literal, Union

import pytest
from pydantic import BaseModel, ConfigDict, Field

from sphale_cli.case import CaseError, case_from_dict, case_from_toml, case_to_toml, load_case
from sphale_cli.case.docgen import render_reference
from sphale_cli.case.loading import apply_overrides, parse_override
from sphale_cli.case.schema import Case

ROOT = Path(__file__).resolve().parents[1]
CASES = sorted((ROOT / "cases").glob("**/*.toml"))
REFERENCE = ROOT / "docs" / "case-reference.md"
R1 = ROOT / "cases" / "riemann_r1.toml"
R2 = ROOT / "cases" / "riemann_r2.toml"
TAYLOR_GREEN = ROOT / "cases" / "ci" / "taylor_green_re100_dx50.toml"


def _case_id(path: Path) -> str:
    return str(path.relative_to(ROOT / "cases"))


# --- shipped cases -----------------------------------------------------------------------
def test_cases_are_shipped():
    assert CASES, "no case files under cases/"


@pytest.mark.parametrize("path", CASES, ids=_case_id)
def test_shipped_case_loads(path):
    case = load_case(path)
    assert isinstance(case, Case)


@pytest.mark.parametrize("path", CASES, ids=_case_id)
def test_a_shipped_case_with_a_larger_ssp_step_takes_it_at_its_viscous_limit_too(path):
    """An integrator with SSP coefficient C > 1 pays C times ssprk3's evaluations for C times its step; where the
    viscous limit sets the step, a viscous_cfl left at ssprk3's default would pay without the step (as
    taylor_green_re10 did). Either the viscous limit is scaled by C or it does not bind (at rest, lowest speed c0)."""
    from sphale_cli.case.schema import SSP_COEFFICIENTS, Time

    case = load_case(path)
    ssp = SSP_COEFFICIENTS[case.time.integrator]
    if ssp == 1.0 or case.fluid.viscosity == 0.0 or case.particles.layout != "cartesian":
        return
    particles = case.particles
    dx = min((hi - lo) / n for (lo, hi), n in zip(particles.bounds, particles.counts()))
    h = case.scheme.beta * dx
    acoustic = case.time.cfl * h / case.eos.c0
    viscous = case.time.viscous_cfl * h * h * case.eos.rho0 / case.fluid.viscosity
    ssprk3_margin = Time.model_fields["viscous_cfl"].default
    assert viscous > acoustic or case.time.viscous_cfl >= ssp * ssprk3_margin, (
        f"viscous limit {viscous:.3g} binds below the acoustic {acoustic:.3g} at viscous_cfl "
        f"{case.time.viscous_cfl} (ssprk3's margin x {ssp:g} = {ssp * ssprk3_margin:g})")


@pytest.mark.parametrize("path", CASES, ids=_case_id)
def test_resolved_case_round_trips(path):
    case = load_case(path)
    text = case_to_toml(case)
    again = case_from_toml(text, source="<resolved>")
    assert again == case
    assert case_to_toml(again) == text


# --- the generated reference -------------------------------------------------------------
def test_reference_is_up_to_date():
    assert REFERENCE.exists(), "docs/case-reference.md is missing: run `make docs`"
    assert REFERENCE.read_text(encoding="utf-8") == render_reference(), (
        "docs/case-reference.md is stale (the schema changed): run `make docs`")


def test_docgen_module_prints_the_reference():
    result = subprocess.run([sys.executable, "-m", "sphale_cli.case.docgen"], cwd=ROOT,
                            capture_output=True, text=True, encoding="utf-8", check=True)
    assert result.stdout == render_reference()


def _dotted_keys(model: type[BaseModel], prefix: str = "") -> set[str]:
    """Every key path of the schema, walked independently of docgen."""
    keys: set[str] = set()
    for name, field in model.model_fields.items():
        path = f"{prefix}.{name}" if prefix else name
        keys.add(path)
        annotation = field.annotation
        members = getattr(annotation, "__args__", (annotation,))
        for member in members:
            if isinstance(member, type) and issubclass(member, BaseModel):
                keys |= _dotted_keys(member, path)
    return keys


def test_reference_documents_every_key():
    text = render_reference()
    missing = sorted(k for k in _dotted_keys(Case) if f"`{k}`" not in text and f"`[{k}]`" not in text)
    assert not missing, f"keys absent from the reference: {missing}"
    for tag in ('kind = "tait"', 'kind = "tammann"', 'layout = "cartesian"', 'kind = "riemann"',
                'kind = "exact_riemann"', 'kind = "none"'):
        assert f"`{tag}`" in text
    assert "`float > 0`" in text and "`int > 0`" in text and "`list[float]`" in text
    assert '`"eulerian" \\| "lagrangian"`' in text
    assert "Barotropic Tait law" in text  # a union member's docstring
    sections = [line for line in text.splitlines() if line.startswith("## `[")]
    assert sections == [f"## `[{name}]`" for name in Case.model_fields]


def test_reference_is_generated_not_copied():
    """A new field, a new union member and a nested table appear without touching docgen."""
    class Section(BaseModel):
        model_config = ConfigDict(extra="forbid", frozen=True)

    class Inner(Section):
        depth: Annotated[float, Field(ge=0.0)] = Field(1.5, description="Inner depth.")

    class Alpha(Section):
        """The alpha variant."""
        kind: Literal["alpha"]
        level: int = Field(3, gt=0, le=9, description="Alpha level.")

    class Beta(Section):
        """The brand-new beta variant."""
        kind: Literal["beta"]
        inner: Inner = Inner()
        mode: Literal["fast", "slow"] | None = Field(None, description="How.")

    class Probe(Section):
        at: list[float] = Field(description="Probe position.")

    class Root(Section):
        model: Annotated[Union[Alpha, Beta], Field(discriminator="kind")]
        probes: list[Probe] = Field([], description="Probes.")

    text = render_reference(Root)
    for expected in ("## `[model]`", '### `kind = "alpha"`', '### `kind = "beta"`',
                     "The brand-new beta variant.", "`[model.inner]`", "`model.inner.depth`",
                     "`float >= 0`", "`1.5`", "`int in (0, 9]`", '`"fast" \\| "slow"`', "unset",
                     "## `[[probes]]`", "`probes[].at`", "Array of tables"):
        assert expected in text, expected


# --- overrides ---------------------------------------------------------------------------
def test_override_float():
    assert parse_override("time.end=2e-5") == (["time", "end"], 2e-5)
    case = load_case(R1, ["time.end=2e-5"])
    assert case.time.end == 2e-5 and isinstance(case.time.end, float)


def test_override_list_inside_an_inline_table():
    case = load_case(R1, ["initial.left.velocity=[60.0]"])
    assert case.initial.left.velocity == [60.0]
    assert case.initial.left.density == 1100.0  # the rest of the inline table is kept


def test_override_bare_word_is_a_string():
    assert parse_override("frame.kind=eulerian") == (["frame", "kind"], "eulerian")
    assert load_case(R1, ["frame.kind=eulerian"]).frame.kind == "eulerian"


def test_override_path_is_a_string():
    assert parse_override("output.directory=runs/x") == (["output", "directory"], "runs/x")
    case = load_case(R1, ["output.directory=runs/x"])
    assert case.output.directory == "runs/x" and case.output_directory() == "runs/x"


def test_override_creates_missing_tables():
    assert apply_overrides({}, ["a.b.c=1"]) == {"a": {"b": {"c": 1}}}
    assert "fluid" not in tomllib.loads(R1.read_text())
    case = load_case(R1, ["fluid.body_force=[-9.81]"])
    assert case.fluid.body_force == [-9.81]


def test_ssprk43_takes_twice_the_courant_number_of_ssprk3():
    case = load_case(R1, ['time.integrator="ssprk43"', "time.cfl=2.0", "time.viscous_cfl=2.0"])
    assert (case.time.integrator, case.time.cfl, case.time.viscous_cfl) == ("ssprk43", 2.0, 2.0)


def test_overrides_apply_in_order():
    assert load_case(R1, ["time.end=1e-6", "time.end=3e-6"]).time.end == 3e-6


@pytest.mark.parametrize("text", ["noequals", ".end=1", "time..end=1", "=1"])
def test_malformed_override(text):
    with pytest.raises(CaseError) as error:
        load_case(R1, [text])
    assert error.value.source == "--set"
    assert error.value.messages


def test_override_into_a_value_is_an_error():
    with pytest.raises(CaseError, match="time.end.x"):
        load_case(R1, ["time.end.x=1"])


# --- malformed cases ---------------------------------------------------------------------
def _build(base: Path, overrides=(), drop=(), edit=None):
    text = base.read_text()
    if edit is not None:
        old, new = edit
        assert old in text
        return case_from_toml(text.replace(old, new, 1), overrides, source=base.name)
    data = tomllib.loads(text)
    for section in drop:
        del data[section]
    return case_from_dict(apply_overrides(data, overrides), source=base.name)


# (id, base case, build keywords, substrings the message must contain: the path, the value)
MALFORMED = [
    ("negative-density", R1, {"overrides": ["initial.left.density=-1100.0"]},
     ["initial.left.density", "-1100.0"]),
    ("tait-gamma-one", R1, {"overrides": ["eos.gamma=1.0"]}, ["eos.gamma", "1.0", "greater than 1"]),
    ("tammann-gamma-below-one", R2, {"overrides": ["eos.gamma=0.9"]}, ["eos.gamma", "0.9", "greater than 1"]),
    ("cfl-zero", R1, {"overrides": ["time.cfl=0"]}, ["time.cfl", "0", "(0, 1]"]),
    ("cfl-above-one", R1, {"overrides": ["time.cfl=1.5"]}, ["time.cfl", "1.5", "(0, 1]"]),
    ("cfl-above-the-ssprk43-coefficient", R1, {"overrides": ['time.integrator="ssprk43"', "time.cfl=2.5"]},
     ["time.cfl", "2.5", "ssprk43", "(0, 2]"]),
    ("unknown-integrator", R1, {"overrides": ['time.integrator="rk4"']}, ["time.integrator", "rk4", "ssprk43"]),
    ("unknown-nad-bounds", R1, {"overrides": ['mood.nad_bounds="step"']}, ["mood.nad_bounds", "step", "stage_and_step"]),
    ("tait-with-pressure", R1, {"overrides": ["initial.left.pressure=1e5"]},
     ["initial.left.pressure", "100000.0", "tait"]),
    ("tammann-without-pressure", R2,
     {"overrides": ["initial.right={ density = 1000.0, velocity = [0.0] }"]},
     ["initial.right.pressure", "required", "tammann"]),
    ("tammann-p-plus-pc-zero", R2, {"overrides": ["initial.right.pressure=-3e8"]},
     ["initial.right.pressure", "-300000000.0", "p + pc"]),
    ("tammann-p-plus-pc-negative", R2, {"overrides": ["initial.left.pressure=-4e8"]},
     ["initial.left.pressure", "-400000000.0", "p + pc"]),
    ("unknown-key", R1, {"overrides": ["eos.gama=7.0"]}, ["eos.gama", "unknown key", "7.0"]),
    ("unknown-eos-kind", R1, {"overrides": ["eos.kind=murnaghan"]}, ["eos", "murnaghan", "tait"]),
    ("velocity-length", R1, {"overrides": ["initial.left.velocity=[0.0, 0.0]"]},
     ["initial.left.velocity", "[0.0, 0.0]", "1 components"]),
    ("count-and-spacing", R1, {"overrides": ["particles.spacing=0.001"]},
     ["particles", "count", "spacing"]),
    ("interface-outside", R1, {"overrides": ["initial.interface=0.2"]},
     ["initial.interface", "0.2", "[0.0, 0.1]"]),
    ("bounds-reversed", R1, {"overrides": ["particles.bounds=[0.1, 0.0]"]},
     ["particles", "bounds[0]", "[0.1, 0.0]"]),
    ("bounds-empty", R1, {"overrides": ["particles.bounds=[0.1, 0.1]"]},
     ["particles", "bounds[0]", "[0.1, 0.1]"]),
    ("not-toml", R1, {"edit": ("[eos]", "[eos")}, ["not valid TOML", "line"]),
    ("missing-time", R1, {"drop": ["time"]}, ["time", "required but missing"]),
    # -rho0 U0^2 / 2 = -0.5 Pa under the Tait floor -rho0 c0^2 / gamma = -0.366 Pa: the run stopped at its first step
    # with a NaN time step and no particle named
    ("taylor-green-under-tait-floor", TAYLOR_GREEN, {"overrides": ["eos.c0=1.6"]},
     ["initial.speed", "eos.c0 = 1.6", "-0.5 Pa", "-0.365714 Pa", "1.871 m/s"]),
]


@pytest.mark.parametrize("base, build, expected", [m[1:] for m in MALFORMED],
                         ids=[m[0] for m in MALFORMED])
def test_malformed_case(base, build, expected):
    with pytest.raises(CaseError) as error:
        _build(base, **build)
    messages = error.value.messages
    assert messages and all(isinstance(m, str) and m for m in messages)
    joined = "; ".join(messages)
    for part in expected:
        assert part in joined, f"{part!r} not in {joined!r}"
    assert str(error.value).startswith(base.name + ": ")


def test_unreadable_case_file(tmp_path):
    with pytest.raises(CaseError, match="cannot read"):
        load_case(tmp_path / "absent.toml")


def test_an_initial_state_the_eos_cannot_hold_is_an_input_error():
    """What the schema cannot see (a snapshot mapped onto another layout, a density the EOS turns negative) is
    checked at set-up as MOOD's PAD checks a step, and named by particle and position."""
    import numpy as np

    from sphale_cli.assemble import _check_admissible, eos_parameters
    eos_kind, eos = eos_parameters(load_case(R2).eos)
    x = np.array([[0.0], [0.5], [1.0]])
    V = np.full(3, 0.5)
    # density, momentum, total energy per unit volume; the middle particle's energy is under the stiffened
    # gas's floor (p + pc <= 0)
    U = np.array([[1000.0, 0.0, 1e9], [1000.0, 0.0, 1.0], [1000.0, 0.0, 1e9]])
    _check_admissible(x[[0, 2]], V[[0, 2]], U[[0, 2]], eos_kind, eos)
    with pytest.raises(CaseError) as error:
        _check_admissible(x, V, U, eos_kind, eos)
    assert "particle 1 at x = (0.5)" in str(error.value) and "p + pc" in str(error.value)
