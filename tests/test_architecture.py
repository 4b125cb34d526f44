"""The package's structure as tests: no import cycle, each module imports only the layers below
it, no function-level import of the package's own modules outside the CLI, and the config layer
(and ``marine-ftc check``) never loads numba. See docs/architecture.md."""

from __future__ import annotations

import ast
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "marine_ftc"

#: layer of each top-level module or subpackage; a module may import its own layer and below
LAYERS = {
    "_version": 0, "_numba_cache": 0, "errors": 0, "formatting": 0,
    "config": 1,
    "vehicle": 2, "thrusters": 2, "faults": 2, "disturbance": 2, "reference": 2, "preview": 2, "metrics": 2,
    "sensors": 2, "estimation": 2,
    "controllers": 3,
    "sim": 4, "simulate": 4, "scenario": 4,
    "lower_bound": 5, "gym_env": 5,
    "campaign": 6, "campaign_exec": 6, "campaign_report": 6, "_campaign_preload": 6,
    "report": 7, "reproduce": 7, "plots": 7, "benchmark": 7, "realism": 7,
    "cli_common": 8, "cli_campaign": 8, "cli_benchmark": 8, "cli": 8,
}
#: modules whose function-level imports of the package are deliberate (start-up time of the CLI)
LAZY_OK = ("cli", "cli_campaign", "cli_benchmark")


def module_name(path: Path) -> str:
    rel = path.relative_to(SRC.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def modules() -> dict[str, Path]:
    return {module_name(p): p for p in SRC.rglob("*.py")}


def imports_of(path: Path, known: set[str]):
    """(imported module, line, at module level?) for every import of the package in ``path``."""
    tree = ast.parse(path.read_text())
    top = {id(n) for n in tree.body}
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [node.module] + [f"{node.module}.{a.name}" for a in node.names
                                     if f"{node.module}.{a.name}" in known]
        else:
            continue
        for name in names:
            if name.startswith("marine_ftc.") and name in known:
                yield name, node.lineno, id(node) in top


def graph() -> dict[str, set[str]]:
    mods = modules()
    known = set(mods)
    return {m: {dep for dep, _, _ in imports_of(p, known) if dep != m}
            for m, p in mods.items() if m != "marine_ftc"}  # the root facade imports lazily


def layer(mod: str) -> int:
    return LAYERS[mod.split(".")[1]]


def test_every_module_has_a_layer():
    missing = sorted({m.split(".")[1] for m in modules() if m != "marine_ftc"} - set(LAYERS))
    assert not missing, f"add these to LAYERS (and docs/architecture.md): {missing}"


def test_no_import_cycle():
    g = graph()
    index, low, stack, on, cycles = {}, {}, [], set(), []

    def strong(v):  # Tarjan's strongly connected components
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in g.get(v, ()):
            if w not in g:
                continue
            if w not in index:
                strong(w)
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
            if len(comp) > 1:
                cycles.append(sorted(comp))

    sys.setrecursionlimit(10000)
    for v in g:
        if v not in index:
            strong(v)
    assert not cycles, f"import cycles: {cycles}"


def test_imports_go_down_the_layers():
    bad = []
    for mod, deps in graph().items():
        for dep in deps:
            if dep != "marine_ftc" and layer(dep) > layer(mod):
                bad.append(f"{mod} (layer {layer(mod)}) imports {dep} (layer {layer(dep)})")
    assert not bad, "\n".join(sorted(bad))


def test_no_function_level_import_of_the_package_outside_the_cli():
    mods = modules()
    known = set(mods)
    bad = [f"{mod}:{line} imports {dep} inside a function"
           for mod, p in mods.items() if mod != "marine_ftc" and mod.split(".")[1] not in LAZY_OK
           for dep, line, at_top in imports_of(p, known) if not at_top]
    assert not bad, "\n".join(bad)


def _fresh(code: str) -> str:
    # 600 s: a fresh clone's first simulation compiles its kernels (~80 s for aofc on an idle
    # 2-core machine, more beside another test worker); the cache only helps once warm
    out = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True,
                         text=True, check=True, timeout=600)
    return out.stdout.strip()


def test_the_config_layer_does_not_import_numba():
    assert _fresh("""
        import sys
        import marine_ftc.config as c
        c.validate_scenario(c.builtin_scenario("six-thrusters").model_dump(mode="json"))
        print("numba" in sys.modules)
    """) == "False"


@pytest.mark.parametrize("target", ["paper", "file"])
def test_marine_ftc_check_does_not_import_numba(target, tmp_path):
    path = tmp_path / "s.toml"
    if target == "file":
        from marine_ftc.config import builtin_scenario, to_toml

        path.write_text(to_toml(builtin_scenario("lawnmower")))
    arg = "paper" if target == "paper" else str(path)
    assert _fresh(f"""
        import sys
        from typer.testing import CliRunner
        from marine_ftc.cli import app
        result = CliRunner().invoke(app, ["check", {arg!r}])
        assert result.exit_code == 0, result.output
        print("numba" in sys.modules)
    """) == "False"


def test_optional_dependencies_fail_with_the_extra_to_install(monkeypatch):
    from marine_ftc.errors import MissingDependency, require

    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed -> ImportError
    with pytest.raises(MissingDependency, match=r"pip install 'marine-ftc\[dask\]'") as info:
        require("distributed", "running a campaign on a Dask cluster", "dask")
    assert isinstance(info.value, ImportError) and info.value.exit_code == 1


def test_the_main_job_needs_neither_dask_nor_gymnasium():
    assert _fresh("""
        import sys
        sys.modules["distributed"] = sys.modules["dask"] = sys.modules["gymnasium"] = None
        from marine_ftc.config import builtin_scenario
        from marine_ftc.simulate import simulate
        import marine_ftc.reproduce, marine_ftc.campaign, marine_ftc.cli
        sc = builtin_scenario("calm")
        sc = sc.model_copy(update={"simulation": sc.simulation.model_copy(update={"duration": 12.0})})
        print(simulate(sc, "aofc").metrics["diverged"])
    """) == "False"


def test_the_package_level_names_resolve_in_a_fresh_interpreter():
    # marine_ftc.simulate once recursed without end: the lazy attribute imported itself
    assert _fresh("""
        import marine_ftc
        from marine_ftc import Scenario, SimulationResult, builtin_scenario, load_scenario, simulate
        import marine_ftc.simulate as module
        print(simulate is module is marine_ftc.simulate, callable(simulate.simulate),
              SimulationResult is module.SimulationResult, isinstance(builtin_scenario("calm"), Scenario),
              load_scenario is marine_ftc.config.load_scenario)
    """) == "True True True True True"
