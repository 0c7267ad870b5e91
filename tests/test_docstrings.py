"""Every public function, class and method documents itself in numpydoc form.

Public means: in a module outside ``rotflow.cli`` whose dotted path has no part starting with "_", listed in its ``__all__``
(or, for a module without ``__all__``, not starting with "_"); for classes, also their public methods
and properties. Each needs a docstring; callables with parameters need a ``Parameters`` section that
names exactly the parameters of the signature (``self``/``cls``, ``*args`` and ``**kwargs`` aside), and
every function and class an ``Examples`` section (run by ``--doctest-modules``). Properties need a
summary line only. The application (``rotflow.cli``) is not API: its docstrings are one paragraph.
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil
import warnings

import numpydoc.docscrape as numpydoc
import pytest

import rotflow


def _modules():
    names = [rotflow.__name__]
    for info in pkgutil.walk_packages(rotflow.__path__, prefix="rotflow."):
        if any(part.startswith("_") for part in info.name.split(".")[1:]) or info.name.startswith("rotflow.cli"):
            continue  # private, or the application (cli/: one-paragraph docstrings)
        names.append(info.name)
    return sorted(names)


def _public(module):
    names = getattr(module, "__all__", None)
    if names is None:
        names = [n for n, obj in vars(module).items() if not n.startswith("_") and getattr(obj, "__module__", None) == module.__name__]
    for name in names:
        obj = getattr(module, name)
        if getattr(obj, "__module__", None) != module.__name__:
            continue  # re-exported: checked where it is defined
        if inspect.isclass(obj):
            yield name, obj
            for mname, member in vars(obj).items():
                if mname.startswith("_"):
                    continue
                if isinstance(member, property):
                    yield f"{name}.{mname}", member
                elif inspect.isfunction(member) or isinstance(member, (staticmethod, classmethod)):
                    yield f"{name}.{mname}", getattr(obj, mname)
        elif inspect.isfunction(obj):
            yield name, obj


def _parameters(obj) -> list[str]:
    target = obj.__init__ if inspect.isclass(obj) else obj
    if inspect.isclass(obj) and target is object.__init__:
        return []
    try:
        sig = inspect.signature(target)
    except (TypeError, ValueError):  # pragma: no cover - builtins
        return []
    out = []
    for p in sig.parameters.values():
        if p.name in ("self", "cls") or p.kind in (p.VAR_POSITIONAL, p.VAR_KEYWORD):
            continue
        out.append(p.name)
    return out


def _variadic(obj) -> set[str]:
    """Names of ``*args`` / ``**kwargs``-style parameters: documenting them is allowed, not required."""
    target = obj.__init__ if inspect.isclass(obj) else obj
    try:
        sig = inspect.signature(target)
    except (TypeError, ValueError):  # pragma: no cover - builtins
        return set()
    return {p.name for p in sig.parameters.values() if p.kind in (p.VAR_POSITIONAL, p.VAR_KEYWORD)}


def _problems(qualname: str, obj) -> list[str]:
    doc = inspect.getdoc(obj)
    if not doc:
        return [f"{qualname}: no docstring"]
    if isinstance(obj, property):
        return []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        parsed = numpydoc.ClassDoc(obj, config={"show_class_members": False}) if inspect.isclass(obj) else numpydoc.FunctionDoc(obj)
    problems = []
    wanted = _parameters(obj)
    if dataclass_fields := getattr(obj, "__dataclass_fields__", None):
        # a dataclass documents its fields as Attributes; Parameters then name any others
        documented = {n for p in parsed["Attributes"] + parsed["Parameters"] for n in p.name.replace(" ", "").split(",")}
        wanted = [w for w in wanted if w not in dataclass_fields or w not in documented]
    documented = []
    for p in parsed["Parameters"]:
        documented += [n.strip().lstrip("*") for n in p.name.split(",")]
    if wanted and not parsed["Parameters"]:
        problems.append(f"{qualname}: no Parameters section (parameters {wanted})")
    else:
        missing = [w for w in wanted if w not in documented]
        extra = [d for d in documented if d and d not in wanted and d not in _variadic(obj)]
        if missing:
            problems.append(f"{qualname}: parameters not documented: {missing}")
        if extra:
            problems.append(f"{qualname}: documented parameters not in the signature: {extra}")
    if not parsed["Examples"]:
        problems.append(f"{qualname}: no Examples section")
    return problems


@pytest.mark.parametrize("module_name", _modules())
def test_public_api_has_numpydoc(module_name):
    module = importlib.import_module(module_name)
    assert inspect.getdoc(module), f"{module_name}: no module docstring"
    problems = []
    for qualname, obj in _public(module):
        problems += _problems(f"{module_name}.{qualname}", obj)
    assert not problems, "\n".join(problems)
