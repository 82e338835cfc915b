"""The package's layers: the algorithm (the modules at the top of ha3c_teach, and toys/) never
imports the lab or the course, the lab never imports the course (but for its command line, the one door to every
command, `class` included), and no module imports itself back through others (no import circle, lazy imports
inside functions included)."""
import ast
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parent.parent / "ha3c_teach"
ENTRY = {"ha3c_teach.__main__"}      # `python -m ha3c_teach`: the one door from the top into the lab's cli


def module_name(path: Path) -> str:
    parts = path.relative_to(PKG.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {module_name(p): p for p in PKG.rglob("*.py")}


def imports(name: str) -> set[str]:
    """The package modules `name` imports, anywhere in its file."""
    path = MODULES[name]
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out = set()
    tree = ast.parse(path.read_text())
    typing_only = {id(n) for b in ast.walk(tree) if isinstance(b, ast.If) and ast.unparse(b.test).endswith("TYPE_CHECKING")
                   for n in ast.walk(b)}          # imports for annotations only run no code
    for node in ast.walk(tree):
        if id(node) in typing_only:
            continue
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names if a.name.startswith("ha3c_teach")}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            elif (node.module or "").startswith("ha3c_teach"):
                target = node.module
            else:
                continue
            for a in node.names:      # `from . import results` imports the module ha3c_teach.results
                out.add(f"{target}.{a.name}" if f"{target}.{a.name}" in MODULES else target)
    return {m for m in out if m in MODULES and m != name}


def layer(name: str) -> str:
    for sub in ("lab", "course"):
        if name == f"ha3c_teach.{sub}" or name.startswith(f"ha3c_teach.{sub}."):
            return sub
    return "algorithm"


ALLOWED = {"algorithm": {"algorithm"}, "lab": {"algorithm", "lab"}, "course": {"algorithm", "lab", "course"}}
DOORS = {"ha3c_teach.lab.cli": {"algorithm", "lab", "course"}}     # the command line hands each command to its layer


def test_the_module_list_is_read():
    assert {"ha3c_teach.agent", "ha3c_teach.lab.sweep", "ha3c_teach.course.exercises.nb04"} <= set(MODULES)
    assert "ha3c_teach.config" in imports("ha3c_teach.agent")
    assert "ha3c_teach.results" in imports("ha3c_teach.loop")          # `from . import results`


@pytest.mark.parametrize("name", sorted(set(MODULES) - ENTRY))
def test_a_layer_imports_only_downward(name):
    allowed = DOORS.get(name, ALLOWED[layer(name)])
    wrong = sorted(m for m in imports(name) if layer(m) not in allowed)
    assert not wrong, f"{name} ({layer(name)}) imports {wrong}: the {layer(name)} may import only {sorted(allowed)}"


def test_no_import_circle():
    graph = {m: imports(m) for m in MODULES}
    state: dict[str, int] = {}

    def visit(m, path):
        state[m] = 1
        for n in sorted(graph[m]):
            if state.get(n) == 1:
                raise AssertionError("import circle: " + " -> ".join(path[path.index(n):] + [n]))
            if n not in state:
                visit(n, path + [n])
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m, [m])


def test_config_is_validated_without_any_agent():
    import subprocess
    import sys
    code = ("import sys, ha3c_teach.config as c; c.validate(c.make_config('ha3c'));"
            "print(sorted(m for m in sys.modules if m in ('ha3c_teach.agent', 'ha3c_teach.sac', 'ha3c_teach.families')))")
    # Importing ha3c_teach runs its __init__, which exposes HA3C; the config module itself must not need it.
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert "ha3c_teach.families" not in out and "ha3c_teach.sac" not in out


# The lab's parts: its front door (cli, and train, the one path of `train`) is imported by no part; the parts in
# folders (sweep/, report/, bench/) each import only the algorithm, the flat modules of the lab and, where named
# below, another folder (a report labels a sweep's runs by the sweep's grid).
LAB_FRONT = {"ha3c_teach.lab.cli", "ha3c_teach.lab.train"}
LAB_FOLDERS = ("sweep", "report", "bench")
FOLDER_MAY_IMPORT = {"report": {"sweep"}, "sweep": set(), "bench": set()}


def lab_folder(name: str) -> str | None:
    parts = name.split(".")
    return parts[2] if len(parts) > 2 and parts[1] == "lab" and parts[2] in LAB_FOLDERS else None


def test_the_lab_folders_are_read():
    for folder in LAB_FOLDERS:
        assert f"ha3c_teach.lab.{folder}" in MODULES and any(m.startswith(f"ha3c_teach.lab.{folder}.") for m in MODULES)
    assert lab_folder("ha3c_teach.lab.sweep.grid") == "sweep" and lab_folder("ha3c_teach.lab.peers") is None


@pytest.mark.parametrize("name", sorted(m for m in MODULES if m.startswith("ha3c_teach.lab.")))
def test_the_lab_front_door_is_imported_by_no_part(name):
    front = sorted(m for m in imports(name) if m in LAB_FRONT and not (name, m) == ("ha3c_teach.lab.cli", "ha3c_teach.lab.train"))
    assert not front, f"{name} imports {front}: the command line's modules sit above the lab's parts"


@pytest.mark.parametrize("name", sorted(m for m in MODULES if lab_folder(m)))
def test_a_lab_folder_imports_only_the_folders_it_names(name):
    own = lab_folder(name)
    other = sorted({lab_folder(m) for m in imports(name)} - {None, own} - FOLDER_MAY_IMPORT[own])
    assert not other, f"{name} imports the lab's {other}: {own}/ may import only {sorted(FOLDER_MAY_IMPORT[own]) or 'no other folder'}"


@pytest.mark.parametrize("path", sorted(p for p in (PKG / "lab").rglob("*.py")), ids=lambda p: str(p.relative_to(PKG)))
def test_a_lab_module_reads_in_one_sitting(path):
    lines = len(path.read_text().splitlines())
    assert lines < 400, f"{path.relative_to(PKG)} has {lines} lines; split it by idea (the lab keeps modules under 400)"
