"""Generated code against the symbolic model, and regeneration drift."""
import subprocess
import sys

import numpy as np
import pytest

import flexexo
from flexexo import _compile
from flexexo.model import codegen


def test_generated_equals_symbolic_at_random_states():
    errors = codegen.compare_with_symbolic(n=100, seed=12)
    worst = max(errors, key=errors.get)
    assert errors[worst] < codegen.CODEGEN_RTOL, f"{worst}: {errors[worst]:.2e}"


def test_regeneration_matches_committed_files(tmp_path):
    written = codegen.write(tmp_path)
    assert {p.name for p in written} == {"model.json", "model.c"}
    for path in written:
        committed = codegen.GENERATED_DIR / path.name
        new, old = path.read_text(), committed.read_text()
        if new != old:
            first = next(i for i, (a, b) in enumerate(zip(new, old)) if a != b) if len(new) == len(old) else min(len(new), len(old))
            pytest.fail(f"{path.name} differs from the committed file at character {first}; "
                        "run `python -m flexexo.model.codegen` and commit the result")


def test_generated_files_carry_the_header():
    assert codegen.HEADER in (codegen.GENERATED_DIR / "model.json").read_text()
    assert (codegen.GENERATED_DIR / "model.c").read_text().startswith("/* " + codegen.HEADER)


def test_import_needs_neither_sympy_nor_compiler():
    code = ("import sys, flexexo, numpy as np;"
            "flexexo.plant_rhs(np.zeros(8), [0, 0], flexexo.Params.paper());"
            "print('sympy' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env={"PATH": "/nonexistent", "HOME": "/tmp"}, check=True)
    assert out.stdout.strip() == "False"


def test_compiled_c_agrees_with_serialized(tmp_path, rng):
    lib = flexexo.model.dynamics.compile_generated_c(cache_dir=tmp_path)
    if lib is None:
        pytest.skip("no C compiler on this machine")
    x, p = codegen.random_states(50, seed=5)
    for name in ("plant_rhs", "mass_matrix", "linearization", "equivalent_control"):
        ext, ser = flexexo.model.dynamics.compiled_function(name, lib), flexexo.casadi_function(name)
        for k in range(50):
            args = [x[k] if ser.name_in(i) == "x" else p[k] if ser.name_in(i) == "p"
                    else rng.uniform(-1, 1, ser.size1_in(i)) for i in range(ser.n_in())]
            a, b = ext(*args), ser(*args)
            for ra, rb in zip(a if isinstance(a, tuple) else (a,), b if isinstance(b, tuple) else (b,)):
                np.testing.assert_allclose(np.array(ra), np.array(rb), rtol=codegen.CODEGEN_RTOL,
                                           atol=codegen.CODEGEN_RTOL * np.abs(np.array(rb)).max())


@pytest.mark.parametrize("fault", ["replaced", "hash record missing", "group-writable"])
def test_compiled_function_refuses_a_library_it_cannot_vouch_for(tmp_path, fault):
    lib = flexexo.model.dynamics.compile_generated_c(cache_dir=tmp_path)
    if lib is None:
        pytest.skip("no C compiler on this machine")
    flexexo.model.dynamics.compiled_function("plant_rhs", lib)  # the library as built loads
    if fault == "replaced":
        data = bytearray(lib.read_bytes())
        data[-1] ^= 1
        lib.write_bytes(bytes(data))
    elif fault == "hash record missing":
        lib.with_name(lib.name + ".sha256").unlink()
    else:
        lib.chmod(0o775)
    with pytest.raises(ValueError, match=r"^library: expected a library made by compile_generated_c"):
        flexexo.model.dynamics.compiled_function("plant_rhs", lib)


def test_missing_compiler_falls_back(monkeypatch, tmp_path):
    monkeypatch.setattr(_compile, "find_compiler", lambda: None)
    assert flexexo.model.dynamics.compile_generated_c(cache_dir=tmp_path) is None
    assert list(tmp_path.iterdir()) == []


def test_failed_compile_leaves_nothing(tmp_path):
    if _compile.find_compiler() is None:
        pytest.skip("no C compiler on this machine")
    assert _compile.compile_c_source("this is not C", "broken", cache_dir=tmp_path) is None
    assert [p for p in tmp_path.rglob("*") if p.is_file()] == []
