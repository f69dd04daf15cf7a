"""The deploy workflow runs exactly the README's book command, publishes what it builds, and is
a valid GitHub Actions workflow (checked offline against the schema check-jsonschema vendors)."""
import re
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
WORKFLOW = ROOT / ".github" / "workflows" / "book.yml"


def _readme_commands():
    """The commands of the README's Quick start block, in order."""
    text = (ROOT / "README.md").read_text()
    block = re.search(r"## Quick start.*?```bash\n(.*?)```", text, re.S).group(1)
    return [line.strip() for line in block.splitlines() if line.strip()]


@pytest.fixture(scope="module")
def workflow():
    data = yaml.safe_load(WORKFLOW.read_text())
    data["on"] = data.pop(True, data.get("on"))  # YAML 1.1 reads the key `on` as true
    return data


def test_the_workflow_runs_the_readmes_book_command(workflow):
    book = _readme_commands()[0]
    assert book == "bash scripts/book.sh"
    runs = [s.get("run") for s in workflow["jobs"]["build"]["steps"]]
    assert book in runs


def test_it_publishes_the_built_book_on_each_push_to_main(workflow):
    assert workflow["on"]["push"]["branches"] == ["main"]
    steps = workflow["jobs"]["build"]["steps"]
    upload = [s for s in steps if s.get("uses", "").startswith("actions/upload-pages-artifact@")]
    assert [s["with"]["path"] for s in upload] == ["_build/html"]
    # built before it is uploaded
    assert steps.index(upload[0]) > [s.get("run") for s in steps].index("bash scripts/book.sh")
    deploy = workflow["jobs"]["deploy"]
    assert deploy["needs"] == "build"
    assert any(s.get("uses", "").startswith("actions/deploy-pages@") for s in deploy["steps"])
    assert workflow["permissions"] == {"contents": "read", "pages": "write", "id-token": "write"}


def _validate(path):
    return subprocess.run([sys.executable, "-m", "check_jsonschema", "--builtin-schema",
                           "vendor.github-workflows", str(path)],
                          capture_output=True, text=True, timeout=120)


def test_the_workflow_is_valid_against_the_vendored_schema(tmp_path):
    out = _validate(WORKFLOW)
    assert out.returncode == 0, out.stdout + out.stderr
    # and the check can fail: a job without runs-on, a trigger that does not exist
    broken = tmp_path / "broken.yml"
    broken.write_text(WORKFLOW.read_text().replace("    runs-on: ubuntu-latest\n    container",
                                                   "    container", 1))
    assert _validate(broken).returncode != 0
    broken.write_text(WORKFLOW.read_text().replace("  workflow_dispatch:", "  on_every_full_moon:"))
    assert _validate(broken).returncode != 0


def test_the_book_command_executes_every_page_against_the_current_code():
    """Sphinx rereads only the pages whose source changed, so after a change of the package an
    incremental build would keep pages executed against the old code: the book command removes
    Sphinx's saved environment before it builds."""
    lines = [ln.strip() for ln in (ROOT / "scripts" / "book.sh").read_text().splitlines()
             if ln.strip() and not ln.strip().startswith("#")]
    build = next(i for i, ln in enumerate(lines) if ln.startswith("jupyter-book build"))
    assert "rm -rf _build/.doctrees" in lines[:build], lines
