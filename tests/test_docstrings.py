"""Every public name of the package has a docstring: the API reference is the docstrings, read
with ``help()`` or ``pydoc inthydro.NAME``, and docs/api.md tours them.

A test rather than a generated reference (Sphinx autodoc, pdoc): it needs nothing beyond the test
extras, runs in CI with every other test, and fails naming the function or class that a change
left undocumented, where a generated site would only show it blank.  Public means: in a module
whose dotted name has no part starting with ``_``, a name in its ``__all__`` (or, without one,
every name not starting with ``_``) bound to a class or function defined in ``inthydro``.  Its
own ``__doc__`` counts, not one inherited from a base class."""
import importlib
import inspect
import pkgutil

import inthydro


def public_modules():
    names = ["inthydro"] + [m.name for m in pkgutil.walk_packages(inthydro.__path__, "inthydro.")]
    return [name for name in names if not any(part.startswith("_") for part in name.split("."))]


def public_names(module):
    names = getattr(module, "__all__", None)
    if names is None:
        names = [name for name in vars(module) if not name.startswith("_")]
    return names


def test_every_public_class_and_function_has_a_docstring():
    missing, seen = set(), 0
    for name in public_modules():
        try:
            module = importlib.import_module(name)
        except ImportError as exc:          # an optional dependency (mpi4py) absent
            assert exc.name and not exc.name.startswith("inthydro"), (name, exc)
            continue
        assert (module.__doc__ or "").strip(), f"module {name} has no docstring"
        for attr in public_names(module):
            obj = getattr(module, attr)
            if not (inspect.isclass(obj) or inspect.isfunction(obj)):
                continue
            if not (getattr(obj, "__module__", None) or "").startswith("inthydro"):
                continue
            seen += 1
            if not (obj.__doc__ or "").strip():
                missing.add(f"{obj.__module__}.{obj.__qualname__} (public in {name} as {attr})")
    assert seen > 100                        # the search finds what is there
    assert not missing, "public names without a docstring:\n" + "\n".join(sorted(missing))
