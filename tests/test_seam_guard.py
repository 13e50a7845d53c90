"""Guard of the seam (docs/architecture.md): the grid's physics is read from the grid
element, never from ``case.grid`` outside the grid modules, and PLL capabilities come from
the registry. Each guard is paired with a check that it can fail."""

import re
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src" / "dfiglab"

GRID_PHYSICS = re.compile(r"\bgrid_rl\(|\bcapacitor_elastance\(|\bline_impedance_pu\(|"
                          r"\bseries_impedance_ab\(|\.grid\.impedance_pu\b|\.grid\.voltage_pu\b|"
                          r"\b_grid_inductance\(case\)")
GRID_MODULES = {"grids/grid.py", "grids/grid_table.py"}      # the grid elements
ALLOWED = {
    "studies/reproduction.py",   # the paper's SCR study reads the [grid] parameters by design
}


def _readers(files) -> set[str]:
    return {name for name, text in files if GRID_PHYSICS.search(text)}


def _sources():
    for p in SRC.rglob("*.py"):
        rel = p.relative_to(SRC)
        if str(rel) in GRID_MODULES:
            continue
        yield str(rel), p.read_text(encoding="utf-8")


def test_no_module_reads_the_grid_physics_from_the_case():
    assert _readers(_sources()) <= ALLOWED, _readers(_sources()) - ALLOWED


def test_the_grid_guard_can_fail():
    assert _readers([("x.py", "r, l = grid_rl(case)"), ("y.py", "v = c.grid.voltage_pu"),
                     ("z.py", "z = case.grid.scr  # a description")]) == {"x.py", "y.py"}


PLL_NAME_TUPLE = re.compile(r"\(\s*\"(continuous|sampled|symmetrical)\"\s*,\s*\""
                            r"(continuous|sampled|symmetrical)\"")


def test_no_module_lists_pll_types_outside_the_registry():
    offenders = {name for name, text in _sources() if PLL_NAME_TUPLE.search(text)}
    assert offenders == set(), offenders     # the explorer reads dfiglab.devices.pll.pll_names() too


def test_the_pll_guard_can_fail():
    assert PLL_NAME_TUPLE.search('choices=("sampled", "continuous")')
    assert not PLL_NAME_TUPLE.search('types_with("discrete_model")')


# --- the grid-side converter is an element, not a flag (docs/architecture.md) ---------------
GSC_FLAG_READERS = {
    "devices/operating.py": 1,        # steady_state_branches: where the flag becomes an element
    "batched/inputs.py": 1,      # the GSC's refusals (ac_voltage, with the outer loops)
    "explore/limits.py": 1,      # the GSC's own loop delay in the explorer's work bound
    "cli/scan.py": 3,            # the scan command's GSC options (its owner's, to move)
    "network/loadflow.py": 1,    # the network package's turbines (its owner's, to move)
    "network/netfile.py": 1,
    "network/nodal.py": 1,
    "network/statespace.py": 1,
}


def _gsc_flag_reads(files) -> dict[str, int]:
    """Code reads of ``<x>.gsc.enabled`` per file (attribute nodes, not words in strings)."""
    import ast

    out = {}
    for name, text in files:
        n = sum(1 for node in ast.walk(ast.parse(text))
                if isinstance(node, ast.Attribute) and node.attr == "enabled"
                and isinstance(node.value, ast.Attribute) and node.value.attr == "gsc")
        if n:
            out[name] = n
    return out


def test_no_method_branches_on_the_gsc_flag():
    reads = _gsc_flag_reads(_sources())
    extra = {k: v for k, v in reads.items() if v > GSC_FLAG_READERS.get(k, 0)}
    assert extra == {}, extra


def test_the_gsc_flag_guard_can_fail():
    assert _gsc_flag_reads([("a.py", "if case.gsc.enabled:\n    x = 1\n"),
                            ("b.py", "s = 'gsc.enabled'\nb = steady_state_branches(case)\n"),
                            ("c.py", "y = out.final_case.gsc.enabled or c.gsc.enabled\n")]
                           ) == {"a.py": 1, "c.py": 2}
