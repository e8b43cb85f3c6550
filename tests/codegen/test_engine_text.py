"""The integrator's template files: one definition of the status codes, sound text."""

from __future__ import annotations

import ast
from importlib import resources

import pytest

from adaptrack.codegen import STATUS_CODES, _engine
from adaptrack.sim import Status


def test_status_codes_are_the_ones_of_sim_status():
    assert {s.name: s.value for s in Status} == STATUS_CODES
    assert len(set(STATUS_CODES.values())) == len(STATUS_CODES)


def test_the_step_loop_defines_each_status_code_once_from_the_table():
    text = _engine.text("steps")
    tree = ast.parse(text)
    assigned = {
        node.targets[0].id: node.value.value
        for node in tree.body
        if isinstance(node, ast.Assign)
        and isinstance(node.targets[0], ast.Name)
        and node.targets[0].id.startswith("ST_")
    }
    assert assigned == {f"ST_{k}": v for k, v in STATUS_CODES.items()}
    for name in _engine._FILES:
        if name != "steps":
            assert "ST_OK =" not in _engine.text(name), name


@pytest.mark.parametrize("name", _engine._FILES)
def test_every_template_file_has_its_marker_and_compiles(name):
    source = resources.files("adaptrack.codegen").joinpath("_templates", f"{name}.py").read_text()
    assert source.count(_engine.MARKER) == 1
    compile(_engine.text(name), name, "exec")  # the text alone is valid Python


def test_bind_turns_the_loop_parameters_into_the_module_functions():
    loop = "".join(_engine.text(n) for n in ("steps", "batch", "specialized"))
    bound = ast.parse(_engine.bind(loop))
    params = {
        a.arg
        for node in ast.walk(bound)
        if isinstance(node, ast.FunctionDef)
        for a in node.args.args
    }
    names = {node.id for node in ast.walk(bound) if isinstance(node, ast.Name)}
    assert not params & set(_engine.BOUND)
    assert not names & set(_engine.BOUND)
    assert set(_engine.BOUND.values()) <= names
    # the generic text keeps them as parameters of the step loop's entry
    generic = ast.parse(_engine.text("steps"))
    (integrate,) = [
        n for n in generic.body if isinstance(n, ast.FunctionDef) and n.name == "_integrate"
    ]
    assert [a.arg for a in integrate.args.args[:5]] == ["rhs", "control", "guard", "stops", "dims"]


def test_unknown_template_is_refused():
    with pytest.raises(KeyError, match="no integrator template 'nope'"):
        _engine.text("nope")


def test_kernels_integrator_picks_an_engine():
    import numpy as np
    import sympy as sp

    from adaptrack import Plant
    from adaptrack.codegen import CodegenError, Integrator, compile_kernels
    from adaptrack.synthesis._design import Design

    x, u = sp.symbols("x u", real=True)
    plant = Plant(name="int", states=(x,), inputs=(u,), rhs=(u,), outputs=(x,))
    design = Design(
        method="p",
        plant=plant,
        controller_states=(),
        controller_init=(),
        reference_symbols=(),
        reference_orders=(),
        gain_symbols=(),
        gain_values=(),
        control=sp.ImmutableMatrix([-x]),
        controller_rhs=sp.ImmutableMatrix(0, 1, []),
        error=sp.ImmutableMatrix([x]),
        lyapunov=None,
        guard=sp.Integer(1),
    )
    k = compile_kernels(
        design, reference=sp.ImmutableMatrix(0, 1, []), stops=(x - 0.5,), backend="numpy"
    )
    assert k.n_stops == 1
    out = np.empty(1)
    k.stops(0.0, np.array([2.0]), out)
    assert out[0] == 1.5
    generic, special = k.integrator("generic"), k.integrator("specialized")
    assert isinstance(generic, Integrator) and generic.integrate is k.integrate
    assert special.integrate is k.integrate_specialized
    with pytest.raises(CodegenError, match="engine must be one of generic, specialized"):
        k.integrator("fast")
