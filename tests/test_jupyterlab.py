"""The notebooks work where the README runs them: JupyterLab, driven in headless Chromium.

JupyterLab is started from this environment (the ``jupyter-lab`` beside
``sys.executable``) on a free port, with a token and no browser of its own, in a
temporary copy of the book's root: ``_toc.yml``, the notebooks, and, under
``_build/reproduction``, the book's reproduction when one that this code wrote is
at hand (the repository's, or the one the test command's staged book has just
made); otherwise the case chapter reruns it there (about half a minute more), and
must say so. Its settings are the environment's with the project's
(``scripts/jupyterlab_overrides.json``) installed where ``scripts/_env.sh``
installs them; the user's own settings, workspaces and configuration are kept
out, and nothing is fetched from the network.

Case 1's chapter and the interactive chapter are opened and run whole (JupyterLab's
*Run All*), and each must: (a) show no error, (b) show as many figures as its book
page (``scripts/check_book.py``, ``expected_figures``, from the notebook as run),
the interactive chapter's figure inside its widget besides, (c) for the interactive
chapter, draw with Table 2's gains and Table 1's sample time exactly, (d) not be
marked changed by opening it, and (e) leave nothing written in the repository.
The interactive chapter, saved with its widgets and reopened with a new kernel,
shows them again, without "Error displaying widget: model not found".

Needs Debian's chromium and chromium-driver; without them the test is skipped,
and fails instead when FLEXEXO_REQUIRE_BROWSER=1 (as in CI).
"""
import json
import os
import re
import secrets
import shutil
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest

import flexexo
from flexexo.model.params import TABLE1
from flexexo.paper import TABLE2
from flexexo.reproduction import reproduce
from flexexo.reproduction.case_page import CASE_PAGES, STEP_PROBE_FIGURE

ROOT = Path(__file__).resolve().parent.parent
#: Where scripts/_env.sh installs the project's JupyterLab settings, under the app's settings.
OVERRIDES = Path("overrides.d") / "flexexo.json"
CASE = "notebooks/11_case1.ipynb"
INTERACTIVE = "notebooks/40_interactive.ipynb"
WIDGET_ERROR = "Error displaying widget"
#: Seconds allowed for Run All of one chapter (a rerun of the reproduction included).
RUN_TIMEOUT = 300


# --------------------------------------------------------------------------- the environment
def test_env_sh_installs_the_jupyterlab_settings(tmp_path):
    """scripts/_env.sh copies the project's overrides into the environment's JupyterLab
    settings (run here on a stand-in .venv whose requirements stamp is current, so that
    nothing is installed), and does so again after they were changed."""
    for f in ("requirements.txt", "constraints.txt", "pyproject.toml", "scripts/_env.sh",
              "scripts/jupyterlab_overrides.json"):
        (tmp_path / f).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(ROOT / f, tmp_path / f)
    venv = tmp_path / ".venv"
    (venv / "bin").mkdir(parents=True)
    (venv / "bin" / "python").write_text("#!/bin/sh\nexit 1\n")  # must not be called
    (venv / "bin" / "python").chmod(0o755)
    stamp = subprocess.run("cat requirements.txt constraints.txt pyproject.toml | sha256sum",
                           shell=True, cwd=tmp_path, capture_output=True, text=True, check=True)
    (venv / ".requirements.sha256").write_text(stamp.stdout.split()[0] + "\n")
    installed = venv / "share" / "jupyter" / "lab" / "settings" / OVERRIDES
    for _ in range(2):
        proc = subprocess.run(["bash", "-c", "source scripts/_env.sh"], cwd=tmp_path,
                              capture_output=True, text=True)
        assert proc.returncode == 0, proc.stderr
        assert installed.read_bytes() == (ROOT / "scripts/jupyterlab_overrides.json").read_bytes()
        installed.write_text("{}")  # an old copy is replaced
    settings = json.loads((ROOT / "scripts/jupyterlab_overrides.json").read_text())
    assert settings["@jupyter-widgets/jupyterlab-manager:plugin"]["saveState"] is True


def test_jupyterlab_reads_the_settings_of_this_environment():
    """_env.sh's target is where this environment's JupyterLab looks: its app folder is
    ``sys.prefix``'s (unless JUPYTERLAB_DIR moves it)."""
    from jupyterlab.commands import get_app_dir

    if os.environ.get("JUPYTERLAB_DIR"):
        pytest.skip("JUPYTERLAB_DIR moves JupyterLab's app folder")
    assert Path(get_app_dir()).resolve() == (Path(sys.prefix) / "share" / "jupyter" / "lab").resolve()


def test_every_notebook_names_the_installed_kernel():
    """Each notebook's kernelspec is the installed kernel's (name, display name, language) and
    its language_info the kernel's but for the Python version: JupyterLab rewrites both on
    opening a notebook, and marks it changed where they differ."""
    from ipykernel.ipkernel import IPythonKernel
    from jupyter_client.kernelspec import KernelSpecManager, NoSuchKernel

    notebooks = sorted((ROOT / "notebooks").glob("*.ipynb")) + [ROOT / "book" / "intro.ipynb"]
    ksm = KernelSpecManager()
    language = {k: v for k, v in IPythonKernel.language_info.items() if k != "version"}
    wrong = []
    for nb in notebooks:
        meta = json.loads(nb.read_text())["metadata"]
        spec = meta.get("kernelspec", {})
        try:
            installed = ksm.get_kernel_spec(spec.get("name", ""))
        except NoSuchKernel:
            wrong.append(f"{nb.name}: kernel {spec.get('name')!r} is not installed")
            continue
        want = {"name": spec["name"], "display_name": installed.display_name,
                "language": installed.language}
        if spec != want:
            wrong.append(f"{nb.name}: kernelspec {spec} instead of {want}")
        if meta.get("language_info") != language:
            wrong.append(f"{nb.name}: language_info {meta.get('language_info')} instead of {language}")
    assert not wrong, "\n".join(wrong)


def test_the_interactive_chapter_gives_the_readmes_commands():
    """Its "Run it yourself" box: the README's first Quick-start command (which creates the
    environment), then the README's command that opens the notebooks in JupyterLab."""
    readme = (ROOT / "README.md").read_text()
    quick = re.search(r"## Quick start.*?```bash\n(.*?)```", readme, re.S).group(1).splitlines()
    lab_command = re.search(r"`(\.venv/bin/jupyter lab [^`]+)`", readme).group(1)
    cells = json.loads((ROOT / INTERACTIVE).read_text())["cells"]
    boxes = [m.group(1) for c in cells if c["cell_type"] == "markdown"
             for m in re.finditer(r":::\{admonition\} Run it yourself\n(.*?)\n:::", "".join(c["source"]), re.S)]
    assert len(boxes) == 1, "no 'Run it yourself' box in the interactive chapter"
    block = re.search(r"```bash\n(.*?)```", boxes[0], re.S).group(1).splitlines()
    assert block == [quick[0], lab_command]


# --------------------------------------------------------------------------- JupyterLab
def _reusable_reproduction():
    """A complete reproduction that this code wrote, or None."""
    stage = os.environ.get("FLEXEXO_BOOK_STAGE")
    candidates = [ROOT / reproduce.BOOK_REPRODUCTION]
    if stage:
        candidates.append(Path(stage) / reproduce.BOOK_REPRODUCTION)
    stamp = reproduce.fingerprint()
    for folder in candidates:
        f = folder / "fingerprint.txt"
        if (f.is_file() and f.read_text().strip() == stamp and (folder / "matrix.json").is_file()
                and (folder / "numbers.json").is_file()):
            return folder
    return None


def _repository_state():
    """What git reports of the repository, untracked and ignored files included but ``_build``."""
    if shutil.which("git") is None or not (ROOT / ".git").exists():
        return None
    proc = subprocess.run(["git", "status", "--porcelain", "--ignored"], cwd=ROOT,
                          capture_output=True, text=True)
    if proc.returncode != 0:
        return None
    return sorted(line for line in proc.stdout.splitlines() if not line[3:].startswith("_build/"))


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Lab:
    """A JupyterLab server on a copy of the book, and a headless Chromium driving it."""

    def __init__(self, home: Path, check_book):
        from jupyterlab.commands import get_app_dir

        self.check_book = check_book
        self.root = home / "book"
        (self.root / "notebooks").mkdir(parents=True)
        shutil.copy(ROOT / "_toc.yml", self.root / "_toc.yml")
        for nb in (ROOT / "notebooks").glob("*.ipynb"):
            shutil.copy(nb, self.root / "notebooks" / nb.name)
        self.reused = _reusable_reproduction()
        if self.reused is not None:
            shutil.copytree(self.reused, self.root / reproduce.BOOK_REPRODUCTION)
        settings = home / "app-settings"
        env_settings = Path(get_app_dir()) / "settings"
        if env_settings.is_dir():
            shutil.copytree(env_settings, settings)
        (settings / OVERRIDES).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(ROOT / "scripts" / "jupyterlab_overrides.json", settings / OVERRIDES)
        self.port, self.token = _free_port(), secrets.token_hex(16)
        env = {k: v for k, v in os.environ.items()
               if not k.startswith(("JUPYTER", "JPY_")) and k != "MPLBACKEND"}
        package = str(Path(flexexo.__file__).resolve().parents[1])
        env.update(JUPYTER_CONFIG_DIR=str(home / "config"), JUPYTER_DATA_DIR=str(home / "data"),
                   JUPYTER_RUNTIME_DIR=str(home / "runtime"),
                   JUPYTERLAB_SETTINGS_DIR=str(home / "user-settings"),
                   JUPYTERLAB_WORKSPACES_DIR=str(home / "workspaces"),
                   PYTHONPATH=os.pathsep.join([package] + [p for p in
                                               os.environ.get("PYTHONPATH", "").split(os.pathsep) if p]),
                   PYTHONDONTWRITEBYTECODE="1")
        args = [str(Path(sys.executable).with_name("jupyter-lab")), "--no-browser",
                f"--ServerApp.port={self.port}", "--ServerApp.port_retries=0",
                "--ServerApp.ip=127.0.0.1", f"--IdentityProvider.token={self.token}",
                f"--ServerApp.root_dir={self.root}", f"--LabApp.app_settings_dir={settings}",
                "--LabApp.expose_app_in_browser=True", "--LabApp.news_url=None",
                "--LabApp.extension_manager=readonly",
                "--LabApp.check_for_updates_class=jupyterlab.NeverCheckForUpdate"]
        if hasattr(os, "geteuid") and os.geteuid() == 0:
            args.append("--allow-root")  # CI's container runs as root
        self.log = open(home / "jupyterlab.log", "w")
        self.server = subprocess.Popen(args, cwd=self.root, env=env, stdout=self.log,
                                       stderr=subprocess.STDOUT)
        self.drv = None
        try:
            self._wait_for_server(home / "jupyterlab.log")
            self.drv = self._browser(home / "chromium")
        except BaseException:
            self.close()
            raise

    def _wait_for_server(self, log: Path, timeout: float = 120.0):
        url = f"http://127.0.0.1:{self.port}/api/status?token={self.token}"
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if self.server.poll() is not None:
                pytest.fail(f"JupyterLab exited ({self.server.returncode}):\n{log.read_text()[-3000:]}")
            try:
                with urllib.request.urlopen(url, timeout=5) as r:
                    if r.status == 200:
                        return
            except OSError:
                time.sleep(0.5)
        pytest.fail(f"JupyterLab did not answer in {timeout:.0f} s:\n{log.read_text()[-3000:]}")

    def _browser(self, profile: Path):
        from selenium import webdriver
        from selenium.webdriver.chrome.service import Service

        check_book = self.check_book
        chromium, driver = check_book.find_browser()
        opts = webdriver.ChromeOptions()
        opts.binary_location = chromium
        # The book's flags, but the server on this machine is reachable: every other name fails.
        flags = [f for f in check_book.CHROMIUM_FLAGS if not f.startswith("--host-resolver-rules")]
        for flag in flags + ["--host-resolver-rules=MAP * ~NOTFOUND, EXCLUDE 127.0.0.1",
                             f"--user-data-dir={profile}"]:
            opts.add_argument(flag)
        drv = webdriver.Chrome(options=opts, service=Service(executable_path=driver))
        drv.set_script_timeout(RUN_TIMEOUT + 60)
        drv.set_page_load_timeout(60)
        return drv

    def close(self):
        if self.drv is not None:
            self.drv.quit()
        if self.server.poll() is None:
            self.server.terminate()
            try:
                self.server.wait(timeout=30)
            except subprocess.TimeoutExpired:
                self.server.kill()
                self.server.wait()
        self.log.close()

    # ---- driving the page
    def call(self, script: str, *args):
        """Run ``script`` (the body of an async function of ``app``, ``path``, ``args``) in the
        page; return its value, or fail with the error it raised."""
        wrapped = """
const done = arguments[arguments.length - 1];
const [path, ...args] = arguments;
(async () => {
  for (let i = 0; i < 1200 && !window.jupyterapp; i++) await new Promise(r => setTimeout(r, 100));
  const app = window.jupyterapp;
  if (!app) throw new Error('JupyterLab did not start in the page');
  await app.restored;
  const panel = async () => {
    for (let i = 0; i < 1200; i++) {
      const w = [...app.shell.widgets('main')].find(x => x.context && x.context.path === path);
      if (w) { await w.context.ready; return w; }
      await new Promise(r => setTimeout(r, 100));
    }
    throw new Error('the notebook ' + path + ' did not open');
  };
  const idle = async (p) => {
    await p.sessionContext.ready;
    for (let i = 0; i < 10 * %d; i++) {
      const k = p.sessionContext.session && p.sessionContext.session.kernel;
      const busy = p.content.widgets.some(c => c.model.type === 'code' &&
          (c.promptNode && c.promptNode.textContent.includes('*')));
      if (k && k.status === 'idle' && !busy) return;
      await new Promise(r => setTimeout(r, 100));
    }
    throw new Error('the kernel did not become idle');
  };
  %s
})().then(v => done({value: v}), e => done({error: String(e && e.stack || e)}));
""" % (RUN_TIMEOUT, script)
        got = self.drv.execute_async_script(wrapped, *args)
        if "error" in got:
            pytest.fail(f"in the page: {got['error']}")
        return got.get("value")

    def open(self, path: str):
        """Open ``path`` in JupyterLab, in a fresh page; wait for its kernel to be idle."""
        self.drv.get(f"http://127.0.0.1:{self.port}/lab/tree/{path}?token={self.token}")
        return self.call("const p = await panel(); await idle(p); "
                         "await new Promise(r => setTimeout(r, 1000)); return p.context.model.dirty;",
                         path)

    def metadata(self, path: str):
        return self.call("const p = await panel(); return p.context.model.toJSON().metadata;", path)

    def run_all(self, path: str) -> dict:
        """Run All; once the kernel is idle, the notebook as it stands (nbformat JSON)."""
        return self.call("""
const p = await panel();
app.shell.activateById(p.id);
await app.commands.execute('notebook:run-all-cells');
await idle(p);
await new Promise(r => setTimeout(r, 1500));  // widget messages after the last reply
await idle(p);
return p.context.model.toJSON();""", path)

    def shown(self, path: str) -> dict:
        """What the page shows of the notebook: images in outputs (outside and inside widgets),
        widgets that failed to display, the text of the widgets' outputs and the tracebacks
        among them (a widget's callback fails there, not in the notebook's outputs)."""
        return self.call("""
const p = await panel();
const node = p.content.node;
const imgs = [...node.querySelectorAll('.jp-OutputArea-output img')];
const inWidget = imgs.filter(i => i.closest('.widget-output'));
return {images: imgs.length - inWidget.length, widgetImages: inWidget.length,
        widgetErrors: [...node.querySelectorAll('.jp-OutputArea-output')]
            .map(o => o.textContent).filter(t => t.includes('%s')).map(t => t.slice(0, 200)),
        widgetText: [...node.querySelectorAll('.widget-output')]
            .map(o => o.textContent).join('\\n'),
        widgetTracebacks: [...node.querySelectorAll('.widget-output [data-mime-type="application/vnd.jupyter.stderr"]')]
            .map(o => o.textContent).filter(t => /Traceback|Error/.test(t)).map(t => t.slice(-600)),
        sliders: node.querySelectorAll('.widget-slider, .jupyter-widget-slider').length,
        progressBars: node.querySelectorAll('.widget-hprogress').length};""" % WIDGET_ERROR,
                         path)

    def settled(self, path: str, done, timeout: float = 60.0) -> dict:
        """:meth:`shown` once ``done(shown)`` holds and the page has stopped changing with the
        kernel idle (a widget may redraw after the cell that made it has finished, e.g. when
        the browser snaps a slider's value), or as it stands after ``timeout`` seconds. The
        widgets are scrolled into view first, as a reader would see them."""
        self.call("""
const p = await panel();
for (const o of p.content.node.querySelectorAll('.widget-output, .jupyter-widgets')) {
  o.scrollIntoView(); await new Promise(r => setTimeout(r, 200));
}""", path)
        end, last = time.monotonic() + timeout, None
        while True:
            self.call("await idle(await panel());", path)
            shown = self.shown(path)
            failed = shown["widgetErrors"] or shown["widgetTracebacks"]
            if failed or time.monotonic() > end or (done(shown) and shown == last):
                return shown
            last = shown
            time.sleep(1.0)

    def save_and_close(self, path: str):
        """Save the notebook, shut its kernel down and close it."""
        self.call("""
const p = await panel();
app.shell.activateById(p.id);
await app.commands.execute('docmanager:save');
await p.sessionContext.shutdown();
p.dispose();""", path)


@pytest.fixture(scope="module")
def check_book(load_module):
    return load_module("scripts/check_book.py")


@pytest.fixture(scope="module")
def lab(tmp_path_factory, check_book):
    why = check_book.browser_missing()
    if why:
        if os.environ.get("FLEXEXO_REQUIRE_BROWSER") == "1":
            pytest.fail(f"FLEXEXO_REQUIRE_BROWSER=1, but {why}")
        pytest.skip(why)
    before = _repository_state()
    server = Lab(tmp_path_factory.mktemp("jupyterlab"), check_book)
    try:
        yield server
    finally:
        server.close()
    after = _repository_state()
    assert after == before, (f"running the notebooks wrote into the repository: "
                             f"{sorted(set(after or []) - set(before or []))}")


def _changes(before, after, at=()) -> list:
    """The dotted keys at which two metadata dicts differ."""
    if isinstance(before, dict) and isinstance(after, dict):
        return [c for k in sorted(set(before) | set(after))
                for c in _changes(before.get(k), after.get(k), at + (k,))]
    return [] if before == after else [".".join(at)]


#: What opening a notebook still changes: the kernel's Python version, which JupyterLab copies
#: into ``language_info`` and which no committed notebook can match in every environment.
KERNEL_VERSION = ["language_info.version"]


def _opens_unchanged(lab, path):
    """(d) Opening ``path`` changes nothing of the notebook but the kernel's Python version."""
    dirty = lab.open(path)
    after = lab.metadata(path)
    changes = _changes(json.loads((lab.root / path).read_text())["metadata"], after)
    assert changes in ([], KERNEL_VERSION), f"opening {path} changes its metadata at {changes}: {after}"
    assert dirty == bool(changes), (dirty, changes)


def _errors(nb: dict) -> list:
    return [f"cell {i}: {o.get('ename')}: {o.get('evalue')}"
            for i, c in enumerate(nb["cells"]) if c["cell_type"] == "code"
            for o in c.get("outputs", []) if o.get("output_type") == "error"]


def _book_figures(check_book, nb: dict, path: str, tmp_path: Path) -> int:
    """Figures the book page of ``path`` shows for this run of its notebook."""
    executed = tmp_path / "executed"
    (executed / path).parent.mkdir(parents=True, exist_ok=True)
    (executed / path).write_text(json.dumps(nb))
    return check_book.expected_figures(tmp_path / "html", path.removesuffix(".ipynb"), executed)


def _outputs_text(nb: dict) -> str:
    return "\n".join("".join(o.get("text", "")) + "".join(o.get("data", {}).get("text/plain", ""))
                     for c in nb["cells"] if c["cell_type"] == "code" for o in c.get("outputs", []))


def test_case_1_runs_whole_in_jupyterlab(lab, check_book, tmp_path):
    _opens_unchanged(lab, CASE)
    nb = lab.run_all(CASE)
    assert _errors(nb) == []
    ran = re.search(r"Running the reproduction \(\d+ runs of the cases\) into \S+, since .+: "
                    r"about \d+ (s|min) on \d+ cores?", _outputs_text(nb))
    shown = lab.shown(CASE)
    if lab.reused is None:
        assert ran, "the chapter reran the reproduction without saying so"
        assert shown["progressBars"] == 1, shown  # tqdm's, a widget in JupyterLab
    else:
        assert not ran, f"the reproduction in {lab.reused} was not reused"
        assert shown["progressBars"] == 0, shown
    want = _book_figures(check_book, nb, CASE, tmp_path)
    # glued for the book and shown in Jupyter: the rungs' figures and the step probe's
    assert want == len(CASE_PAGES["case1"].figures) + len([STEP_PROBE_FIGURE]) > 1
    assert shown["images"] == want, shown
    assert shown["widgetErrors"] == [] and shown["widgetTracebacks"] == [], shown


def test_the_interactive_chapter_draws_table_2_and_reopens_with_its_widgets(lab, check_book, tmp_path):
    _opens_unchanged(lab, INTERACTIVE)
    nb = lab.run_all(INTERACTIVE)
    assert _errors(nb) == []
    shown = lab.settled(INTERACTIVE, lambda shown: shown["widgetImages"] >= 1)
    want = _book_figures(check_book, nb, INTERACTIVE, tmp_path)
    assert want == 1 and shown["images"] == want, shown  # the default setting, below the controls
    assert shown["widgetErrors"] == [] and shown["widgetTracebacks"] == [], shown
    assert shown["sliders"] >= 8, shown
    assert shown["widgetImages"] == 1, f"the widget shows {shown['widgetImages']} figures: {shown}"
    drawn = re.search(r"ISTSMC drawn with λ = (\S+), k1 = (\S+), k2 = (\S+), Ts = (\S+) s",
                      shown["widgetText"])
    assert drawn, shown["widgetText"]
    ist = TABLE2["istsmc"]
    assert [float(v) for v in drawn.groups()] == [ist["lam"], ist["k1"], ist["k2"], TABLE1["Ts"]]

    lab.save_and_close(INTERACTIVE)
    saved = json.loads((lab.root / INTERACTIVE).read_text())
    state = saved["metadata"].get("widgets", {}).get("application/vnd.jupyter.widget-state+json", {})
    views = {o["data"]["application/vnd.jupyter.widget-view+json"]["model_id"]
             for c in saved["cells"] if c["cell_type"] == "code" for o in c.get("outputs", [])
             if "application/vnd.jupyter.widget-view+json" in o.get("data", {})}
    assert views and views <= set(state.get("state", {})), "the saved notebook lacks its widgets' state"
    lab.open(INTERACTIVE)  # a new page and a new kernel, which holds no widget
    again = lab.settled(INTERACTIVE, lambda shown: shown["sliders"] >= 8 and shown["widgetImages"] == 1,
                        timeout=30)
    assert again["widgetErrors"] == [] and again["widgetTracebacks"] == [], again
    assert again["sliders"] >= 8 and again["widgetImages"] == 1, again
