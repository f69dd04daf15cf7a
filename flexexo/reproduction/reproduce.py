"""The reproduction: every case under every scenario, judged and published.

For each :class:`~flexexo.reproduction.scenarios.Scenario` and each of its seeds,
:func:`run_scenario` runs the cases of :mod:`flexexo.reproduction.cases` and
reduces each run to its numbers (:class:`~flexexo.reproduction.numbers.SeedNumbers`).
:func:`run_all` does it for every scenario, judges every claim
(:func:`~flexexo.reproduction.matrix.judge_all`) and writes ``matrix.json``,
``matrix.md``, ``numbers.json`` (every number of every seed, versioned by
:data:`~flexexo.reproduction.numbers_file.NUMBERS_SCHEMA`) and the runs of seed 0 as
NPZ files under ``data/<scenario>/``, published whole. :func:`load_or_run`
reuses a folder this code wrote; :func:`book_reproduction` is the book's.

How a case is run, whether a scenario is plausible and how the matrix is judged live in
:mod:`~flexexo.reproduction.cases`, :mod:`~flexexo.reproduction.plausibility` and
:mod:`~flexexo.reproduction.matrix`.
"""
from __future__ import annotations

import json
import os
from pathlib import Path

from flexexo import _manifest
from flexexo.reproduction.cases import CASES, case_numbers, run_case, run_record
from flexexo.reproduction.matrix import Matrix, judge_all
from flexexo.reproduction.numbers import SeedNumbers
from flexexo.reproduction.numbers_file import load_numbers, write_numbers
from flexexo.reproduction.plausibility import plausibility
from flexexo.reproduction.scenarios import SCENARIOS, Scenario

__all__ = ["run_scenario", "run_all", "load_or_run", "rerun_notice", "fingerprint", "OUTPUT_ENTRIES",
           "MANIFEST", "BOOK_REPRODUCTION", "book_reproduction", "PROGRESS_FORMS",
           "CORE_SECONDS_PER_RUN"]

#: Where the book's reproduction lives, relative to the book's root (the folder of ``_toc.yml``).
BOOK_REPRODUCTION = Path("_build") / "reproduction"


def book_reproduction(start=None) -> Path:
    """The book's reproduction folder: :data:`BOOK_REPRODUCTION` under the book's root.

    The book's root is the nearest folder, from ``start`` up, that holds
    ``_toc.yml``: the repository's, or the staged copy the test command
    executes the notebooks in. Every chapter reads its numbers and runs from
    this one folder (:func:`load_or_run`).

    Parameters
    ----------
    start : path-like, optional
        Where to start looking; by default the current folder (a chapter's).

    Returns
    -------
    pathlib.Path
        The folder, absolute; it need not exist yet.

    Raises
    ------
    FileNotFoundError
        If neither ``start`` nor a folder above it holds ``_toc.yml``.
    """
    here = Path.cwd() if start is None else Path(start)
    here = here.expanduser().resolve()
    for folder in (here, *here.parents):
        if (folder / "_toc.yml").is_file():
            return folder / BOOK_REPRODUCTION
    raise FileNotFoundError(f"start: expected a folder of the book (with _toc.yml in it or above "
                            f"it), got {str(here)!r}")


def _safe_name(name: str) -> str:
    return name.replace(" ", "_").replace("=", "").replace("λ", "lam")


def run_scenario(sc: Scenario, seed: int = 0, save_dir=None) -> SeedNumbers:
    """Run every case of one scenario for one seed; return its numbers.

    Parameters
    ----------
    sc : Scenario
    seed : int
    save_dir : path-like, optional
        If given, the runs of Cases 1–4 are saved there as NPZ files, with
        ``runs.json`` naming the file of each run.

    Returns
    -------
    SeedNumbers
        The numbers of every case of :data:`~flexexo.reproduction.cases.CASES`
        (:func:`~flexexo.reproduction.cases.case_numbers`), the seed's
        plausibility (:func:`~flexexo.reproduction.plausibility.plausibility`)
        and ``runs``: ``{case: {run name: record}}``
        (:func:`~flexexo.reproduction.cases.run_record`) for every run.
    """
    a = sc.assumptions
    runs = {case: run_case(case, a, seed) for case in CASES}
    cases = {case: case_numbers(case, runs[case], a) for case in CASES}
    numbers = SeedNumbers(**cases, plausibility=plausibility(runs, a, cases["case4"]),
                          runs={case: {name: run_record(r) for name, r in runs[case].items()}
                                for case in CASES})
    if save_dir is not None:
        folder = Path(save_dir)
        folder.mkdir(parents=True, exist_ok=True)
        index = {}
        for case in ("case1", "case2", "case3", "case4"):
            index[case] = {}
            for name, r in runs[case].items():
                file = f"{case}_{_safe_name(name)}.npz"
                r.save(folder / file)
                index[case][name] = file
        # Which file holds which run, in the order the case ran them.
        (folder / "runs.json").write_text(json.dumps(index, indent=1, ensure_ascii=False))
    return numbers


def _task(args):
    key, seed, save_root = args
    from flexexo.reproduction.scenarios import scenario

    sc = scenario(key)
    save = None if save_root is None or seed != 0 else Path(save_root) / key
    # Through the file's form: the claims judge exactly what numbers.json will hold.
    return key, seed, SeedNumbers.from_json(run_scenario(sc, seed, save).to_json())


def run_all(out_dir, scenarios=SCENARIOS, workers: int | None = None, save_runs: bool = True,
            progress: bool = True) -> Matrix:
    """Run every scenario and seed, judge every claim, and publish the results.

    Everything is written into a private folder beside ``out_dir`` and then
    put in its place whole: an interrupted run leaves the previous output
    untouched, and only a run of every scenario of :data:`~flexexo.reproduction.scenarios.SCENARIOS`
    carries ``fingerprint.txt``, written last, which :func:`load_or_run`
    trusts. A folder that holds anything but a reproduction's files is not
    replaced (``ValueError``).

    Parameters
    ----------
    out_dir : path-like
        Output folder: ``matrix.json``, ``matrix.md``, ``numbers.json`` and,
        with ``save_runs``, ``data/<scenario key>/*.npz`` (seed 0).
    scenarios : sequence of Scenario
    workers : int, optional
        Processes to use; by default the number of CPUs (at most 2 tasks
        run per core at once since each task is a whole scenario).
    save_runs : bool
    progress : bool or type
        Show a progress bar: ``True`` for tqdm's text bar (on stderr), or a
        tqdm class (``tqdm.notebook.tqdm``) for that form of bar.

    Returns
    -------
    Matrix
    """
    import multiprocessing
    import shutil
    import tempfile

    from tqdm import tqdm

    if progress is True or progress is False:
        bar_class = tqdm
    else:
        bar_class, progress = progress, True
    final = _output_folder(out_dir)
    _check_publishable(final)
    final.parent.mkdir(parents=True, exist_ok=True)
    _manifest.remove_abandoned(final)
    # Everything is written into a private folder beside the target and published whole;
    # its name carries this process's id, so a later run can tell when its writer is gone.
    out = Path(tempfile.mkdtemp(prefix=f".{final.name}.{os.getpid()}.", suffix=".part",
                                dir=final.parent))
    try:
        scenarios = list(scenarios)
        # The source as the run starts: a file edited during the run makes the stamp stale.
        stamp = fingerprint()
        matrix = _run_all_into(out, scenarios, workers, save_runs, progress, bar_class,
                               multiprocessing)
        if [s.key for s in scenarios] == [s.key for s in SCENARIOS]:
            # Last, and only for a complete run: what the book's chapters trust (load_or_run).
            (out / "fingerprint.txt").write_text(stamp + "\n")
        _write_manifest(out)
        _publish(out, final)
    except BaseException:
        shutil.rmtree(out, ignore_errors=True)
        raise
    return matrix


#: What :func:`run_all` writes at the top of its folder.
OUTPUT_ENTRIES = frozenset({"matrix.json", "matrix.md", "numbers.json", "data", "fingerprint.txt",
                            "manifest.json"})
#: The file in which :func:`run_all` lists every file it wrote, with its SHA-256; a folder is
#: replaced only if it holds exactly those files, unchanged (or fewer of them).
MANIFEST = _manifest.MANIFEST
_MANIFEST_WRITER = "flexexo.reproduction.reproduce.run_all"


def _output_folder(out_dir) -> Path:
    """``out_dir`` resolved; the current folder and its ancestors are refused (replaced whole)."""
    final = Path(out_dir).expanduser().resolve()
    here = Path.cwd().resolve()
    if final == here or final in here.parents:
        raise ValueError(f"out_dir: expected a folder other than the current one or one holding "
                         f"it (the output replaces its folder whole), got {str(out_dir)!r}")
    return final


def _write_manifest(out: Path) -> None:
    _manifest.write(out, _MANIFEST_WRITER)


def _check_publishable(final: Path) -> None:
    _manifest.check(final, _MANIFEST_WRITER, "out_dir", "run_all")


def _publish(work: Path, final: Path) -> None:
    """Replace ``final`` by ``work`` in two renames; the old output is removed only after."""
    import secrets
    import shutil

    _check_publishable(final)  # again: the folder may have changed during the run
    old = None
    if final.exists():
        old = final.with_name(f".{final.name}.{os.getpid()}.{secrets.token_hex(6)}.old")
        os.replace(final, old)
    os.replace(work, final)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def _run_all_into(out, scenarios, workers, save_runs, progress, tqdm, multiprocessing):
    scenarios = list(scenarios)
    tasks = [(s.key, seed, str(out / "data") if save_runs else None)
             for s in scenarios for seed in s.assumptions.seeds]
    workers = workers or os.cpu_count() or 1
    results = {}
    bar = tqdm(total=len(tasks), disable=not progress, desc="reproduce", unit="run")
    if workers > 1 and "fork" in multiprocessing.get_all_start_methods():
        with multiprocessing.get_context("fork").Pool(workers) as pool:
            for key, seed, nums in pool.imap_unordered(_task, tasks):
                results[(key, seed)] = nums
                bar.update(1)
    else:
        for t in tasks:
            key, seed, nums = _task(t)
            results[(key, seed)] = nums
            bar.update(1)
    bar.close()
    numbers = {s.key: [results[(s.key, seed)] for seed in s.assumptions.seeds] for s in scenarios}
    matrix = judge_all(scenarios, numbers)
    write_numbers(out / "numbers.json", numbers)
    (out / "matrix.json").write_text(json.dumps(matrix.to_dict(), indent=1, ensure_ascii=False))
    (out / "matrix.md").write_text(matrix.to_markdown(links=False) + "\n")
    return matrix


def fingerprint() -> str:
    """Hash of the package's source: a saved reproduction is reused only if it matches.

    Returns
    -------
    str
        The first 16 hex digits of the SHA-256 of every ``.py`` file of the
        package (sorted by path) and of ``model/generated/model.json``.
    """
    import hashlib

    h = hashlib.sha256()
    root = Path(__file__).resolve().parents[1]  # the package, above this layer
    for path in sorted(root.rglob("*.py")) + [root / "model" / "generated" / "model.json"]:
        h.update(path.read_bytes())
    return h.hexdigest()[:16]


#: How :func:`load_or_run` may tell that it reruns the reproduction (``progress``).
PROGRESS_FORMS = ("auto", "notebook", "text", "off")
#: Seconds of one core per scenario and seed, with the compiled loops already in the cache:
#: ``time python -m flexexo reproduce`` counted 36.8 s of CPU (user and system, the worker
#: processes included) for the 94 runs, on the two-core machine the book is built on.
#: Only the duration :func:`rerun_notice` announces rests on it.
CORE_SECONDS_PER_RUN = 0.4


def _stale(out: Path):
    """Why the reproduction in ``out`` cannot be reused, or None if it can."""
    stamp = out / "fingerprint.txt"
    if not out.exists():
        return "there is none there yet"
    if not stamp.is_file():
        return "the folder holds no complete reproduction (no fingerprint.txt)"
    saved, now = stamp.read_text().strip(), fingerprint()
    if saved != now:
        return f"the one there was made by other code (fingerprint {saved}, this code's {now})"
    missing = [f for f in ("matrix.json", "numbers.json") if not (out / f).exists()]
    if missing:
        return f"{' and '.join(missing)} {'is' if len(missing) == 1 else 'are'} missing there"
    return None


def _form(progress) -> str:
    """The form of ``progress`` that applies where this runs (see :func:`load_or_run`)."""
    if progress is True or progress is False:
        return "text" if progress else "off"
    if progress not in PROGRESS_FORMS:
        raise ValueError(f"progress: expected one of {list(PROGRESS_FORMS)} or a bool, "
                         f"got {progress!r}")
    if progress != "auto":
        return progress
    import sys

    ipython = sys.modules.get("IPython")
    shell = ipython.get_ipython() if ipython is not None else None
    if getattr(shell, "kernel", None) is None:
        return "text"  # a script, the terminal, IPython's terminal shell
    if "JPY_SESSION_NAME" not in os.environ:
        # A kernel no Jupyter server started (the book's build, nbmake): its output is the
        # page, which shows what the chapter shows and nothing about how it was made.
        return "off"
    try:
        import ipywidgets  # noqa: F401  (tqdm's notebook bar is a widget)
    except ImportError:
        return "text"
    return "notebook"


def rerun_notice(out_dir, why: str, runs: int, cores: int) -> str:
    """The line :func:`load_or_run` shows before it reruns the reproduction.

    Parameters
    ----------
    out_dir : path-like
        Where the reproduction is written.
    why : str
        Why the saved one cannot be used.
    runs : int
        Scenario-seed runs to do.
    cores : int
        Cores they run on.

    Returns
    -------
    str
        One line: what is done, why, where, and about how long it takes
        (:data:`CORE_SECONDS_PER_RUN` per run, spread over the cores).

    Examples
    --------
    >>> rerun_notice("/book/_build/reproduction", "there is none there yet", 94, 2)
    'Running the reproduction (94 runs of the cases) into /book/_build/reproduction, since there is none there yet: about 19 s on 2 cores (more the first time, while its loops compile).'
    """
    seconds = runs * CORE_SECONDS_PER_RUN / max(1, min(cores, runs))
    took = f"{seconds:.0f} s" if seconds < 90 else f"{seconds / 60:.0f} min"
    return (f"Running the reproduction ({runs} runs of the cases) into {out_dir}, since {why}: "
            f"about {took} on {cores} core{'s' if cores != 1 else ''} (more the first time, while "
            f"its loops compile).")


def load_or_run(out_dir, progress="auto") -> tuple:
    """The reproduction saved in ``out_dir`` if this code wrote it; else rerun it.

    Parameters
    ----------
    out_dir : path-like
        Folder of :func:`run_all`'s output. It is reused if its
        ``fingerprint.txt`` matches :func:`fingerprint` and ``matrix.json``
        and ``numbers.json`` exist; otherwise everything is rerun there (a
        stale stamp is removed first) and a new stamp is written.
    progress : {"auto", "notebook", "text", "off"} or bool
        How a rerun says so: ``"text"`` prints one line (:func:`rerun_notice`:
        what, why, where, about how long) and tqdm's text bar to stderr;
        ``"notebook"`` prints the line and shows tqdm's notebook bar (a
        widget); ``"off"`` says nothing. ``"auto"`` is ``"notebook"`` in a
        kernel that a Jupyter server started (JupyterLab: the kernel has
        ``JPY_SESSION_NAME`` in its environment) where ipywidgets is
        installed, ``"text"`` there without ipywidgets and outside a kernel
        (a script, the terminal), and ``"off"`` in a kernel no server started
        (the book's build, nbmake), whose output is the page. ``True`` is
        ``"text"``, ``False`` is ``"off"``. Reusing a saved reproduction is
        silent.

    Returns
    -------
    (Matrix, dict)
        The verdict matrix and the numbers of every scenario and seed,
        ``{scenario key: [SeedNumbers of each seed]}``
        (:func:`~flexexo.reproduction.numbers_file.load_numbers`).

    Raises
    ------
    ValueError
        If ``progress`` is none of the above.
    """
    import sys

    out = Path(out_dir)
    form = _form(progress)
    why = _stale(out)
    if why is not None:
        bar = False
        if form != "off":
            runs = sum(len(s.assumptions.seeds) for s in SCENARIOS)
            line = rerun_notice(out.expanduser().resolve(), why, runs, os.cpu_count() or 1)
            print(line, file=sys.stdout if form == "notebook" else sys.stderr, flush=True)
            if form == "notebook":
                from tqdm.notebook import tqdm as bar
            else:
                bar = True
        run_all(out, progress=bar)  # publishes the whole folder, its stamp included
    matrix = Matrix.from_dict(json.loads((out / "matrix.json").read_text()))
    return matrix, load_numbers(out / "numbers.json")
