"""A kernel's generated text depends only on the model and the program, not on which
programs the process built before (the kernel cache is keyed by the model)."""

from __future__ import annotations

from adaptrack.robots import load_robot
from adaptrack.robots._program import source


def test_program_text_does_not_depend_on_build_order():
    first = load_robot("arm2_ex6_4_1")
    for name in ("Y_slotine_li", "tau", "M"):
        first.program(name)
    second = load_robot("arm2_ex6_4_1")
    assert second is not first
    for name in ("M", "tau", "Y_slotine_li"):
        assert source(second.program(name), name) == source(first.program(name), name), name
