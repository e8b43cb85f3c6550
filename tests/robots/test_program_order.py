"""A kernel's generated text depends only on the model and the program, not on which
programs the process built before (the kernel cache is keyed by the model)."""

from __future__ import annotations

from pathlib import Path

from adaptrack.robots import from_urdf, load_robot
from adaptrack.robots._program import source

DATA = Path(__file__).parent / "data"


def test_program_text_does_not_depend_on_build_order():
    first = load_robot("arm2_ex6_4_1")
    for name in ("Y_slotine_li", "tau", "M"):
        first.program(name)
    second = load_robot("arm2_ex6_4_1")
    assert second is not first
    for name in ("M", "tau", "Y_slotine_li"):
        assert source(second.program(name), name) == source(first.program(name), name), name


def test_base_regressor_is_the_standard_one_cut_to_its_columns():
    """``Y`` is taken from ``Y_standard`` (built anyway for the base parameters): the same
    text as the base columns built alone by a fresh builder, so the cached kernels of
    earlier versions and the numbers stay the same."""
    for robot in (load_robot("arm2_ex6_4_1"), from_urdf(DATA / "rpr.urdf")):
        alone = robot._passes().regressor(robot.base_parameters.columns)
        assert source(robot.program("Y"), "Y") == source(alone, "Y"), robot.name
        assert robot.program("Y").outputs.shape == (robot.n, len(robot.base_parameters.names))
