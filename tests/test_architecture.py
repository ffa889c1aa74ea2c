"""The layers of the package (docs/architecture.md): every module of ``src/inthydro`` is in one
layer, and its imports — at module level and inside functions, relative ones resolved — go to
the same layer or down, never up, and never in a circle."""
from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "src" / "inthydro"
DOC = ROOT / "docs" / "architecture.md"

#: imports that still go up the layers, ``(importer, imported): reason``; the list only shrinks:
#: an entry that no longer occurs fails :func:`test_no_import_goes_up_the_layers`
KNOWN_UPWARD = {}


def modules(package=PACKAGE):
    """``{dotted name: (path, is a package)}`` of every module under ``package``."""
    found = {}
    for path in sorted(package.rglob("*.py")):
        parts = list(path.relative_to(package.parent).with_suffix("").parts)
        is_package = parts[-1] == "__init__"
        if is_package:
            parts = parts[:-1]
        found[".".join(parts)] = (path, is_package)
    return found


def imports(name, path, is_package, known):
    """The package's modules that module ``name`` imports: ``[(module, line)]``, from every
    ``import``/``from … import`` anywhere in its source.  ``from a import b`` with ``b`` a module
    is an edge to ``a.b``; a name that is not a module is an edge to the module it is in."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    here = name if is_package else name.rpartition(".")[0]
    edges = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = here.split(".")[:len(here.split(".")) - node.level + 1]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            subs = [f"{module}.{alias.name}" for alias in node.names]
            targets = [sub for sub in subs if sub in known]
            if len(targets) < len(subs):
                targets.append(module)
        else:
            continue
        for target in targets:
            if target.split(".")[0] != "inthydro":
                continue
            while target not in known:
                target = target.rpartition(".")[0]
            if target != name:
                edges.append((target, node.lineno))
    return edges


def read_layers(text):
    """``{module: layer}`` from the block under "The layers" of docs/architecture.md: one line per layer,
    ``N title: module module …`` (names relative to ``inthydro``; ``inthydro`` is the facade)."""
    block = re.search(r"## The layers\n+```text\n(.*?)```", text, re.S)
    assert block, "docs/architecture.md has no text block under '## The layers'"
    layers = {}
    for line in block.group(1).splitlines():
        number, _, rest = line.partition(" ")
        listed = rest.partition(":")[2].split()
        for module in listed:
            full = module if module == "inthydro" else f"inthydro.{module}"
            assert full not in layers, f"{full} is listed twice in docs/architecture.md"
            layers[full] = int(number)
    return layers


def graph():
    known = modules()
    return known, {name: imports(name, path, pkg, known) for name, (path, pkg) in known.items()}


def circles(edges):
    """The strongly connected components with more than one module (Tarjan), each sorted."""
    index, low, stack, on, found, counter = {}, {}, [], set(), [], [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w, _ in edges[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in edges:
        if v not in index:
            visit(v)
    return found


def upward(edges, layers):
    """``{(importer, imported): [line, …]}`` of every import that goes up the layers."""
    found = {}
    for name, targets in edges.items():
        for target, line in targets:
            if layers[target] > layers[name]:
                found.setdefault((name, target), []).append(line)
    return found


@pytest.fixture(scope="module")
def package():
    known, edges = graph()
    return known, edges, read_layers(DOC.read_text(encoding="utf-8"))


def test_every_module_is_in_one_layer(package):
    known, _, layers = package
    missing = sorted(set(known) - set(layers))
    stale = sorted(set(layers) - set(known))
    assert not missing, f"modules in no layer of docs/architecture.md: {', '.join(missing)}"
    assert not stale, f"docs/architecture.md lists modules that do not exist: {', '.join(stale)}"


def test_no_import_circle(package):
    known, edges, _ = package
    found = circles(edges)
    lines = []
    for component in found:
        inside = set(component)
        for name in component:
            for target, line in edges[name]:
                if target in inside:
                    lines.append(f"{known[name][0].relative_to(ROOT)}:{line} {name} -> {target}")
    assert not found, "import circles:\n" + "\n".join(lines)


def test_no_import_goes_up_the_layers(package):
    known, edges, layers = package
    found = upward(edges, layers)
    new = [f"{known[a][0].relative_to(ROOT)}:{line} {a} (layer {layers[a]}) imports {b} "
           f"(layer {layers[b]})"
           for (a, b), where in sorted(found.items()) if (a, b) not in KNOWN_UPWARD
           for line in where]
    assert not new, "imports up the layers (docs/architecture.md):\n" + "\n".join(new)
    stale = sorted(set(KNOWN_UPWARD) - set(found))
    assert not stale, ("KNOWN_UPWARD lists imports that no longer go up; remove them (and from "
                       f"docs/architecture.md): {stale}")


def test_the_checks_see_a_circle_and_an_upward_import():
    """The checks themselves, on a small graph: a circle through a function-level import and an
    import from a lower layer to a higher one are found."""
    edges = {"a": [("b", 1)], "b": [("c", 2)], "c": [("a", 3)], "d": [("a", 4)]}
    assert circles(edges) == [["a", "b", "c"]]
    assert upward({"a": [("d", 7)], "d": []}, {"a": 1, "d": 2}) == {("a", "d"): [7]}


def test_imports_inside_functions_and_relative_ones_are_read(tmp_path):
    pkg = tmp_path / "inthydro"
    (pkg / "sub").mkdir(parents=True)
    for f in ("__init__.py", "low.py", "sub/__init__.py", "sub/mod.py"):
        (pkg / f).write_text("")
    (pkg / "sub" / "mod.py").write_text("def f():\n    from ..low import x\n    from . import other\n")
    known = modules(pkg)
    path, is_package = known["inthydro.sub.mod"]
    assert imports("inthydro.sub.mod", path, is_package, known) == [("inthydro.low", 2),
                                                                    ("inthydro.sub", 3)]


def private_uses(path, known):
    """Where the module at ``path`` touches a name private to another object or module:
    ``[(line, text)]`` for an attribute ``x._name`` of anything but ``self``, ``cls`` or
    ``super()``, and a ``from … import _name`` of one of the package's names that is not a
    module (``_checks``, ``_version`` are modules, shared by design)."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute) and node.attr.startswith("_") \
                and not node.attr.startswith("__"):
            owner = node.value
            if isinstance(owner, ast.Name) and owner.id in ("self", "cls"):
                continue
            if isinstance(owner, ast.Call) and isinstance(owner.func, ast.Name) \
                    and owner.func.id == "super":
                continue
            found.append((node.lineno, ast.unparse(node)))
        elif isinstance(node, ast.ImportFrom):
            for alias in node.names:
                if alias.name.startswith("_") and not alias.name.startswith("__") \
                        and not any(m.endswith("." + alias.name) for m in known):
                    found.append((node.lineno, f"from {'.' * node.level}{node.module or ''} "
                                               f"import {alias.name}"))
    return found


def test_no_module_touches_another_objects_private_names():
    """An object's ``_names`` are its own: another module reads what it offers in public (a
    function, a property, a returned value), so that a private name can change in one place."""
    known = modules()
    found = [f"{path.relative_to(ROOT)}:{line}: {text}" for name, (path, _) in sorted(known.items())
             for line, text in private_uses(path, known)]
    assert not found, "private names used from outside:\n" + "\n".join(found)


def test_the_private_check_sees_what_it_refuses(tmp_path):
    source = tmp_path / "m.py"
    source.write_text("from .base import _KERNELS\nfrom .. import _checks\n\n"
                      "def f(a):\n    self = a\n    return a._hidden, self._own, super()._x\n")
    assert private_uses(source, {"inthydro._checks"}) == [
        (1, "from .base import _KERNELS"), (6, "a._hidden")]
