"""The house's rules, as tests (README, "The modules"; issue 18).

- import-linter's contracts in ``pyproject.toml``: each layer imports only from below, no
  plotting below the outputs, no Parquet or data frames in the physics, inputs and engine;
- ruff's small rule set (pyflakes, isort order, bugbear) over the package, tests, benchmarks;
- read from the sources here, imports inside functions included (what import-linter's graph
  does not tell apart): no import cycle among the package's modules, no import of a project
  module inside a function, an import of a library inside a function only with a ``# delayed:``
  comment saying why, and no module using another module's private (``_name``) names.
"""

import ast
import re
import subprocess
import sys
from pathlib import Path

from dispersion import cli

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "dispersion"
BIN = Path(sys.executable).parent


def _modules() -> dict[str, Path]:
    out = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = path.relative_to(ROOT).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        out[name] = path
    return out


MODULES = _modules()


def _package_of(name: str) -> str:
    return name if MODULES[name].name == "__init__.py" else name.rpartition(".")[0]


def _imports(name: str, tree: ast.Module):
    """(node, target module, imported name or None, inside a function) of every import."""
    parents = {child: node for node in ast.walk(tree) for child in ast.iter_child_nodes(node)}

    def in_function(node):
        while node in parents:
            node = parents[node]
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)):
                return True
        return False

    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield node, alias.name, None, in_function(node)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = _package_of(name).split(".")
                base = base[:len(base) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module
            for alias in node.names:
                sub = f"{target}.{alias.name}"
                if sub in MODULES:
                    yield node, sub, None, in_function(node)
                else:
                    yield node, target, alias.name, in_function(node)


def _project(target: str) -> bool:
    return target == "dispersion" or target.startswith("dispersion.")


def _parsed():
    """Module name -> (path, source lines, syntax tree) of every module of the package."""
    out = {}
    for name, path in MODULES.items():
        text = path.read_text(encoding="utf-8")
        out[name] = (path, text.splitlines(), ast.parse(text))
    return out


def test_import_linter_contracts_hold():
    done = subprocess.run([str(BIN / "lint-imports"), "--no-cache"], cwd=ROOT,
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-2000:]
    assert "0 broken" in done.stdout


def test_ruff_finds_nothing():
    done = subprocess.run([sys.executable, "-m", "ruff", "check", "--no-cache", "dispersion",
                           "tests", "benchmarks"], cwd=ROOT, capture_output=True, text=True)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-2000:]


def _cycles(graph: dict[str, set]) -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan 1972), or a module that
    imports itself."""
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1 or v in graph.get(v, ()):
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_no_import_cycle_counting_imports_inside_functions():
    graph = {}
    for name, (_, _, tree) in _parsed().items():
        graph[name] = {t for _, t, _, _ in _imports(name, tree) if t in MODULES and t != name}
    assert _cycles(graph) == []


def test_cycle_finder_finds_a_cycle():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert _cycles({"a": {"b"}, "b": set()}) == []


def _says_delayed(lines, i) -> bool:
    """Whether line i, or a line of the block of imports and comments it ends, says
    ``# delayed:``."""
    while i >= 0:
        if "# delayed:" in lines[i]:
            return True
        i -= 1
        if i < 0 or not lines[i].strip().startswith(("import ", "from ", "#")):
            return False
    return False


def _function_imports(parsed) -> list[str]:
    """Imports inside functions that break the rule: of a project module, or of a library
    without a ``# delayed:`` comment on its line or the block of imports above it."""
    bad = []
    for name, (path, lines, tree) in parsed.items():
        for node, target, _, inner in _imports(name, tree):
            if not inner:
                continue
            where = f"{path.name}:{node.lineno}"
            if _project(target):
                bad.append(f"{where}: imports project module {target} inside a function")
            elif not _says_delayed(lines, node.lineno - 1):
                bad.append(f"{where}: imports {target} inside a function without a "
                           f"'# delayed:' comment saying why")
    return bad


def _private_uses(parsed) -> list[str]:
    """Uses of another project module's private names: ``from m import _x`` or ``m._x``."""
    bad = []
    for name, (path, _, tree) in parsed.items():
        aliases = {}  # local name -> the project module it is bound to
        for node, target, imported, _ in _imports(name, tree):
            if not _project(target) or target == name:
                continue
            if imported is not None and imported.startswith("_") and not imported.startswith("__"):
                bad.append(f"{path.name}:{node.lineno}: imports {target}.{imported}")
            if imported is None:
                for alias in node.names:
                    if isinstance(node, ast.ImportFrom) or alias.asname:
                        if target.endswith("." + alias.name) or alias.asname:
                            aliases[alias.asname or alias.name] = target
        for node in ast.walk(tree):
            if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name)
                    and node.value.id in aliases and node.attr.startswith("_")
                    and not node.attr.startswith("__")):
                bad.append(f"{path.name}:{node.lineno}: uses {aliases[node.value.id]}.{node.attr}")
    return bad


def test_imports_inside_functions_only_delay_a_library_and_say_why():
    assert _function_imports(_parsed()) == []


def test_no_module_uses_another_modules_private_names():
    assert _private_uses(_parsed()) == []


def _probe(text):
    name = "dispersion.probe"
    return {name: (Path("probe.py"), text.splitlines(), ast.parse(text))}


def test_the_rules_can_fail():
    assert _function_imports(_probe("def f():\n    from dispersion import stats\n")) == [
        "probe.py:2: imports project module dispersion.stats inside a function"]
    assert _function_imports(_probe("def f():\n    import json\n")) == [
        "probe.py:2: imports json inside a function without a '# delayed:' comment saying why"]
    assert _function_imports(_probe("def f():\n    import json  # delayed: why\n")) == []
    assert _function_imports(_probe("def f():\n    # delayed: why\n    import a\n    import b\n"
                                    "    x = 1\n    import c\n")) == [
        "probe.py:6: imports c inside a function without a '# delayed:' comment saying why"]
    assert _private_uses(_probe("from dispersion import stats\nstats._x\n")) == [
        "probe.py:2: uses dispersion.stats._x"]
    assert _private_uses(_probe("from dispersion.stats import _x\n")) == [
        "probe.py:1: imports dispersion.stats._x"]


def test_the_readmes_example_paths_exist():
    """Every shipped-looking path in the README's command examples (configs/, sites/,
    tests/data/, dispersion/data/) exists; a user's own files are named my-*, yours or ens.nc."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    blocks = re.findall(r"```sh\n(.*?)```", text, re.S)
    paths = {p for block in blocks for p in re.findall(
        r"(?<![\w/.-])((?:configs|sites|tests/data|dispersion/data)/[\w./-]+)", block)}
    assert paths, "no example paths found"
    missing = sorted(p for p in paths if not Path(p).name.startswith("my-")
                     and not (ROOT / p).exists())
    assert missing == []


# What a command imports (issue 22, item 3): each imports only what it uses. matplotlib is for
# the reports alone; pandas for `fly --out` and weather members (pyarrow 26 imports it too, on
# the first pa.array, to_numpy, pa.scalar or fill_null, and pyarrow.dataset on import: the
# storage layer converts through the buffers, rundir.to_arrow and rundir.to_numpy); scipy.fft
# and contourpy for a summary's zones; scipy.special for the draws and the bounds (its import,
# scipy's array-API layer loading numpy.testing and numpy.f2py, is a third of a second);
# scipy.stats for lhs and sobol.

SUMMARY_ONLY = ("matplotlib", "pandas", "scipy.fft", "contourpy", "scipy.stats")


def _loaded_after(code, *heavy):
    """Which of the modules ``heavy`` are in sys.modules after ``code`` has run, quietly, in a
    new interpreter."""
    probe = ("import contextlib, io, sys\nwith contextlib.redirect_stdout(io.StringIO()), "
             "contextlib.redirect_stderr(io.StringIO()):\n"
             + "".join(f"    {line}\n" for line in code.splitlines())
             + f"print(' '.join(m for m in {heavy!r} if m in sys.modules))")
    done = subprocess.run([sys.executable, "-c", probe], cwd=ROOT, capture_output=True,
                          text=True)
    assert done.returncode == 0, done.stderr[-3000:]
    return done.stdout.split()


def test_a_plain_import_of_the_cli_loads_no_plotting_and_no_summary_only_library():
    assert _loaded_after("import dispersion.cli", *SUMMARY_ONLY, "scipy.special") == []


def test_the_engine_and_the_sampler_import_without_scipy():
    assert _loaded_after("import dispersion.flight, dispersion.sampling, dispersion.config",
                         "scipy", "scipy.special", "scipy.fft") == []


def test_fly_loads_no_plotting_and_no_summary_only_library():
    assert _loaded_after("from dispersion import cli\ncli.main(['fly'])", *SUMMARY_ONLY) == []


def test_a_run_without_its_report_loads_no_plotting(tmp_path):
    code = ("from dispersion import cli\n"
            f"cli.main(['run', '-n', '20', '--no-report', '--out', {str(tmp_path)!r}])")
    assert _loaded_after(code, "matplotlib", "scipy.stats") == []


def test_a_run_in_workers_without_its_report_loads_no_pandas_in_the_parent(tmp_path):
    """Two chunks on two workers: the parent draws nothing, but records the chunks and writes
    the summary."""
    code = ("from dispersion import cli\n"
            f"cli.main(['run', '-n', '40', '--chunk-size', '20', '--jobs', '2', '--no-report', "
            f"'--out', {str(tmp_path)!r}, '--run-id', 'r'])")
    assert _loaded_after(code, "pandas", "matplotlib") == []
    assert sorted(p.name for p in (tmp_path / "r" / "samples").glob("*.parquet")) == [
        "part-00000.parquet", "part-00001.parquet"]


WORKER = """from pathlib import Path
import joblib
from dispersion import runner
inputs = runner.load_inputs()
(Path({out!r}) / "samples").mkdir()

def worker(*args):
    runner.run_chunks(*args)
    return [m for m in {heavy!r} if m in sys.modules]

with joblib.parallel_config(backend="loky", n_jobs=2):
    found = joblib.Parallel(n_jobs=2)(joblib.delayed(worker)(
        inputs, {out!r}, "r", 5, [(k, 20, 20 * k)], "random") for k in range(2))
"""


def _loaded_in_workers(out, *heavy):
    """Which of ``heavy`` two loky workers have loaded after each flew and wrote a chunk
    (``runner.run_chunks``, what a run's worker is sent), from a new interpreter."""
    code = WORKER.format(out=str(out), heavy=heavy) + "print(' '.join(sorted(set(sum(found, [])))))"
    done = subprocess.run([sys.executable, "-c", f"import sys\n{code}"], cwd=ROOT,
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr[-3000:]
    assert sorted(p.name for p in (out / "samples").glob("*.parquet")) == [
        "part-00000.parquet", "part-00001.parquet"]
    return done.stdout.split()


def test_a_runs_workers_load_no_pandas(tmp_path):
    assert _loaded_in_workers(tmp_path, "pandas", "matplotlib") == []


def test_stats_check_and_the_summary_load_no_pandas(tmp_path):
    run = tmp_path / "r"
    assert cli.main(["run", "-n", "30", "--chunk-size", "15", "--seed", "3", "--no-report",
                     "--out", str(tmp_path), "--run-id", "r"]) == 0
    assert _loaded_after(f"from dispersion import cli\ncli.main(['stats', {str(run)!r}])",
                         "pandas", "matplotlib") == []
    assert _loaded_after(f"from dispersion import stats\nstats.write_summary({str(run)!r})",
                         "pandas", "matplotlib") == []
    (run / "summary.json").unlink()  # check then summarises the run itself
    assert _loaded_after(f"from dispersion import cli\ncli.main(['check', {str(run)!r}])",
                         "pandas", "matplotlib") == []
    assert (run / "summary.json").exists() is False


def test_the_import_probes_can_fail():
    """The delayed imports do come on first use (a draw, a density fit), and the probe sees
    them."""
    assert _loaded_after("import numpy as np\nfrom dispersion import config, sampling\n"
                         "sampling.inverse_cdf(config.Distribution('x', 'normal', std=1.0), "
                         "0.0, np.array([0.5]))", "scipy.special") == ["scipy.special"]
    assert _loaded_after("import numpy as np\nfrom dispersion.stats import zones\n"
                         "zones.zones_from_points(*np.random.default_rng(0).normal(size=(2, "
                         "400)))", *SUMMARY_ONLY) == ["scipy.fft", "contourpy"]
    # pyarrow's own conversion imports pandas (the reason for rundir.to_arrow; should this
    # fail, pyarrow no longer does, and to_arrow / to_numpy could give way to pyarrow's own)
    assert _loaded_after("import numpy as np, pyarrow as pa\npa.array(np.zeros(3))",
                         "pandas") == ["pandas"]
