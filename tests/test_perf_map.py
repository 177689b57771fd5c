"""tools/perf_map.py names compiled numba functions for perf: the map's entry for a function compiled in this
process is at the address numba's code library gives for it, and the entries do not overlap."""
import importlib.util
from pathlib import Path

import numba
import numpy as np

_TOOL = Path(__file__).resolve().parents[1] / "tools" / "perf_map.py"
_SPEC = importlib.util.spec_from_file_location("perf_map", _TOOL)
perf_map = importlib.util.module_from_spec(_SPEC)
_SPEC.loader.exec_module(perf_map)


def test_the_map_names_a_function_at_its_entry_point(tmp_path):
    @numba.njit(cache=False)
    def scaled_sum(a):
        return 2.0 * a.sum()

    assert scaled_sum(np.ones(3)) == 6.0
    cres = next(iter(scaled_sum.overloads.values()))
    name = cres.fndesc.llvm_func_name
    address = cres.library.get_pointer_to_function(name)
    out = tmp_path / "perf.map"
    assert perf_map.write_perf_map(str(out)) > 0
    rows = [line.split(" ", 2) for line in out.read_text().splitlines()]
    entries = {sym: (int(start, 16), int(size, 16)) for start, size, sym in rows}
    assert entries[name][0] == address
    spans = sorted(entries.values())
    assert all(a + s <= b for (a, s), (b, _) in zip(spans, spans[1:], strict=False))
