"""Packaging: the wheel a user installs is complete, self-contained and runs on its own.

Approach (fast and honest, and why):

1. **Build.** The project's files are copied to a temporary folder (everything but
   version control, virtual environments, build outputs, caches and the notebooks),
   so the build leaves nothing in the work tree, and the wheel is built there by the
   declared backend with ``pip wheel --no-deps``. When this environment already
   satisfies ``[build-system].requires`` the build runs offline
   (``--no-build-isolation --no-index``). Otherwise — as in ``.venv`` today, whose
   setuptools 65.5 predates the SPDX ``license = "MIT"`` that needs setuptools >= 77 —
   pip builds in its usual isolated environment and fetches the declared build
   requirements from the package index, as a user's ``pip install`` would.
2. **Install.** A new virtual environment is made with ``python -m venv --without-pip``
   (no network, about a second) and the wheel — not the source tree, not an editable
   install — is installed into it with ``pip --python <new env> install --no-deps
   --no-index``.
3. **Dependencies.** Installing numpy, scipy, casadi and matplotlib from the index into
   the new environment would take minutes and the network. Instead a ``.pth`` file in
   the new environment appends this environment's site-packages to its path. A path
   appended that way is searched after the new environment's own site-packages, and
   the ``.pth`` files inside it are not run, so this environment's editable-install
   hook never loads: ``flexexo`` can only come from the installed wheel. The probe
   asserts it does (``flexexo.__file__`` and its metadata lie in the new environment),
   and that every third-party module the import and a simulation loaded belongs to the
   wheel's declared ``Requires-Dist`` or their own dependencies — an undeclared
   dependency fails here even though this environment happens to provide it.
4. **Run.** ``python -I`` (isolated: no ``PYTHONPATH``, no user site, no current
   folder on the path) runs a short closed loop from a neutral folder, compiling the
   shipped C code into a fresh cache when a compiler exists, and its states must equal
   those of the same run from the source tree.

The wheel's contents are checked from the archive: the generated model (``model.json``,
``model.c``), the licence file identical to ``LICENSE`` and named in the metadata, the
version of ``pyproject.toml``, and no tests, benchmarks or notebooks.

The module takes about 5 s here (the isolated build about 3 s, most of it pip fetching
setuptools; the new environment, install and probe under 2 s), so it is not marked slow.
"""
from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import sysconfig
import tomllib
import zipfile
from importlib import metadata
from pathlib import Path

import numpy as np
import pytest

import flexexo as fx

ROOT = Path(__file__).resolve().parent.parent
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())
VERSION = PYPROJECT["project"]["version"]

#: Not copied for the build: version control, environments, build outputs, caches, and
#: the notebooks (large, and outside the package's configuration).
_NOT_COPIED = {".git", ".venv", "_build", "build", "dist", "__pycache__", ".pytest_cache",
               ".ipynb_checkpoints", ".stage", "out", "notebooks"}

#: The probe run inside the new environment; prints one JSON object.
PROBE = r"""
import json, math, sys, sysconfig
from importlib import metadata
import flexexo as fx

p = fx.Params.paper()
ref = fx.Reference(fx.Sine(math.radians(-15), 0.5), fx.Sine(math.radians(20), 0.5))
res = fx.simulate(p, fx.ISTSMC.paper(p), ref, 0.5)
outside = [a for a in sys.argv[1:]]
loaded = sorted({name.partition(".")[0] for name, mod in list(sys.modules.items())
                 if any(str(getattr(mod, "__file__", None) or "").startswith(a) for a in outside)})
dist = metadata.distribution("flexexo")
print(json.dumps({
    "file": fx.__file__, "version": fx.__version__, "dist_version": dist.version,
    "dist_path": str(dist.locate_file("")), "requires": dist.requires or [],
    "purelib": sysconfig.get_paths()["purelib"], "loaded_from_deps": loaded,
    "status": res.status, "x": res.x.tolist()}))
"""


def _env():
    """This process's environment without anything that could put the source on a path."""
    env = {k: val for k, val in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    env["PIP_DISABLE_PIP_VERSION_CHECK"] = "1"
    return env


def _run(cmd, **kw):
    proc = subprocess.run([str(c) for c in cmd], capture_output=True, text=True, env=_env(),
                          timeout=300, **kw)
    assert proc.returncode == 0, (f"{' '.join(map(str, cmd))} exited {proc.returncode}\n"
                                  f"stdout:\n{proc.stdout[-3000:]}\nstderr:\n{proc.stderr[-3000:]}")
    return proc


def _build_requires_met() -> bool:
    from packaging.requirements import Requirement

    for spec in PYPROJECT["build-system"]["requires"]:
        req = Requirement(spec)
        try:
            have = metadata.version(req.name)
        except metadata.PackageNotFoundError:
            return False
        if not req.specifier.contains(have, prereleases=True):
            return False
    return True


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    import shutil

    base = tmp_path_factory.mktemp("packaging")
    src, dist = base / "src", base / "dist"
    shutil.copytree(ROOT, src, symlinks=True, ignore=lambda d, names: [
        n for n in names if n in _NOT_COPIED or n.endswith(".egg-info")])
    cmd = [sys.executable, "-m", "pip", "wheel", "--no-deps", "--quiet", "-w", dist, src]
    if _build_requires_met():
        cmd[4:4] = ["--no-build-isolation", "--no-index"]
    _run(cmd, cwd=base)
    wheels = sorted(dist.glob("*.whl"))
    assert len(wheels) == 1, wheels
    return wheels[0]


def test_wheel_contents(wheel):
    """The wheel ships the generated model and the licence, and nothing of the test suite."""
    assert wheel.name == f"flexexo-{VERSION}-py3-none-any.whl"
    with zipfile.ZipFile(wheel) as z:
        names = z.namelist()
        info = f"flexexo-{VERSION}.dist-info"
        assert "flexexo/model/generated/model.json" in names and "flexexo/model/generated/model.c" in names
        json.loads(z.read("flexexo/model/generated/model.json"))  # a whole, valid file
        licences = [n for n in names if n.startswith(f"{info}/") and n.rsplit("/", 1)[-1] == "LICENSE"]
        assert licences, f"no LICENSE in {info}: {names}"
        assert z.read(licences[0]).decode() == (ROOT / "LICENSE").read_text()
        meta = z.read(f"{info}/METADATA").decode()
    assert "\nLicense-Expression: MIT\n" in meta and "\nLicense-File: LICENSE\n" in meta
    assert f"\nVersion: {VERSION}\n" in meta
    top = {n.split("/", 1)[0] for n in names}
    assert top == {"flexexo", info}, top  # no tests/, benchmarks/, notebooks/, book/ …
    base_names = [n.rsplit("/", 1)[-1] for n in names]
    assert not [n for n in base_names if n.startswith("test_") or n == "conftest.py"]


def test_installed_wheel_runs_on_its_own(wheel, tmp_path):
    """flexexo imported from the installed wheel (not the source tree) simulates a closed
    loop, with the same states as the source tree, using only declared dependencies."""
    env_dir = tmp_path / "env"
    _run([sys.executable, "-m", "venv", "--without-pip", env_dir])
    py = env_dir / "bin" / "python"
    _run([sys.executable, "-m", "pip", "--python", py, "install", "--no-deps", "--no-index",
          "--quiet", wheel])
    site = Path(_run([py, "-I", "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"])
                .stdout.strip())
    assert site.is_relative_to(env_dir)
    here = sorted({sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]})
    (site / "_flexexo_test_dependencies.pth").write_text("\n".join(here) + "\n")
    work = tmp_path / "work"
    work.mkdir()
    probe_env = {"FLEXEXO_CACHE": str(tmp_path / "cache"), "MPLBACKEND": "Agg"}
    proc = subprocess.run([str(py), "-I", "-c", PROBE, *here], capture_output=True, text=True,
                          cwd=work, env={**_env(), **probe_env}, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = json.loads(proc.stdout.strip().splitlines()[-1])

    # flexexo and its metadata come from the new environment, at the declared version
    assert Path(out["file"]).is_relative_to(site), out["file"]
    assert Path(out["dist_path"]).is_relative_to(site), out["dist_path"]
    assert out["version"] == out["dist_version"] == VERSION == fx.__version__

    # it runs, and computes what the source tree computes
    p = fx.Params.paper()
    ref = fx.Reference(fx.Sine(math.radians(-15), 0.5), fx.Sine(math.radians(20), 0.5))
    here_run = fx.simulate(p, fx.ISTSMC.paper(p), ref, 0.5)
    assert out["status"] == "ok"
    np.testing.assert_allclose(np.array(out["x"]), here_run.x, rtol=0, atol=1e-12)

    # every module loaded from the borrowed site-packages is a declared dependency
    undeclared = set(out["loaded_from_deps"]) - _importable_names(_closure(out["requires"]))
    assert not undeclared, f"modules loaded but not from a declared dependency: {sorted(undeclared)}"


def _canon(name: str) -> str:
    import re

    return re.sub(r"[-_.]+", "-", name).lower()


def _closure(requires) -> set[str]:
    """Distributions needed by ``requires`` (no extras), transitively, in this environment."""
    from packaging.requirements import Requirement

    todo, seen = list(requires), set()
    while todo:
        req = Requirement(todo.pop())
        if req.marker is not None and not req.marker.evaluate({"extra": ""}):
            continue
        name = _canon(req.name)
        if name in seen:
            continue
        seen.add(name)
        todo.extend(metadata.requires(req.name) or [])
    return seen


def _importable_names(dists: set[str]) -> set[str]:
    """Top-level module names provided by the distributions ``dists``."""
    return {module for module, owners in metadata.packages_distributions().items()
            if any(_canon(o) in dists for o in owners)}


def test_citation_and_licence_match_the_project():
    """CITATION.cff and LICENSE state the version and licence that pyproject.toml declares."""
    yaml = pytest.importorskip("yaml")
    cff = yaml.safe_load((ROOT / "CITATION.cff").read_text())
    assert cff["cff-version"] == "1.2.0"
    assert cff["version"] == VERSION and cff["license"] == PYPROJECT["project"]["license"] == "MIT"
    assert cff["authors"] == [{"name": "flexexo developers"}]
    paper = cff["references"][0]
    assert (paper["type"], paper["journal"], paper["volume"], paper["issue"], paper["start"],
            paper["year"]) == ("article", "Actuators", 12, 1, 32, 2023)
    assert [a["family-names"] for a in paper["authors"]] == ["Zhang", "Zhang", "Sun"]
    licence = (ROOT / "LICENSE").read_text()
    assert licence.startswith("MIT License\n") and "Copyright (c) 2026 flexexo developers" in licence
