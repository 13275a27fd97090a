"""Load a recipe's `Launcher` without starting anything (``sugar check`` / ``sugar replay``).

``TARGET`` is a recipe file (``recipe.py``) or an importable module (``my_pkg.recipe``),
optionally followed by ``:NAME``. The recipe is imported as a module, as a component process
imports it (never run as ``__main__``, so its guarded ``bringup()`` does not run), and its
Launcher is taken from, in this order:

1. ``:NAME``: the module attribute NAME, a Launcher or a function taking no arguments that returns
   one (or a tuple or list holding one);
2. the one Launcher the module holds at module level;
3. a function ``recipe()`` or ``build()`` of the module taking no arguments, as in 1.

A file inside a package (its directory has an ``__init__.py``) is imported under its dotted name,
so relative imports work. A recipe that would bring the system up when imported (a ``bringup()``
or ``start()`` outside ``if __name__ == "__main__":``) is refused before it is imported; as a
second guard, the import runs with the environment of a component process, in which bringing a
system up raises `ChildOfRecipe`.
"""

from __future__ import annotations

import importlib
import importlib.util
import inspect
import os
import sys
import traceback
from pathlib import Path
from types import ModuleType
from typing import Any

import attrs

from ros_sugar.errors import SugarError

from ..launcher import Launcher
from ..recipe_params import CHILD_ENV, unguarded_bringup

__all__ = ["LoadedRecipe", "RecipeLoadError", "load_recipe"]

CONVENTION = ("a module-level Launcher, a function recipe() or build() returning one, or name it: "
              "recipe.py:NAME")


class RecipeLoadError(SugarError, ValueError):
    """A recipe that cannot be loaded (not found, raises on import, no Launcher found)."""


@attrs.frozen
class LoadedRecipe:
    launcher: Launcher
    module: ModuleType
    source: str  # what the user named (file or module), for messages
    where: str  # how the Launcher was found: "launcher", "recipe()"


def _package_name(path: Path) -> tuple[str, Path]:
    """(dotted module name, the directory to put on sys.path) of a file, inside its packages if any."""
    parts = [path.stem]
    root = path.parent
    while (root / "__init__.py").is_file() and root.name.isidentifier():
        parts.insert(0, root.name)
        root = root.parent
    return ".".join(parts), root


def _import(target: str) -> ModuleType:
    path = Path(target)
    if target.endswith(".py") or path.is_file():
        if not path.is_file():
            raise RecipeLoadError(f"recipe {target!r}: no such file")
        path = path.resolve()
        source = path.read_text(encoding="utf-8")
        try:
            line = unguarded_bringup(source)
        except SyntaxError as exc:
            raise RecipeLoadError(f"recipe {target!r}: syntax error at line {exc.lineno}: {exc.msg}") from exc
        if line is not None:
            raise RecipeLoadError(f"recipe {target!r}: line {line} brings the system up when the file is imported; "
                                  'guard it under `if __name__ == "__main__":` so that it can be checked')
        name, root = _package_name(path)
        if str(root) not in sys.path:
            sys.path.insert(0, str(root))
        if "." in name:
            return importlib.import_module(name)
        spec = importlib.util.spec_from_file_location(name, path)
        assert spec is not None and spec.loader is not None
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        spec.loader.exec_module(module)
        return module
    try:
        return importlib.import_module(target)
    except ModuleNotFoundError as exc:
        if exc.name and target.startswith(exc.name):
            raise RecipeLoadError(f"recipe {target!r}: neither a file nor an importable module") from exc
        raise


def _as_launcher(value: Any) -> Launcher | None:
    if isinstance(value, Launcher):
        return value
    if isinstance(value, (tuple, list)):
        found = [v for v in value if isinstance(v, Launcher)]
        return found[0] if len(found) == 1 else None
    return None


def _call(fn: Any, what: str) -> Launcher:
    try:
        inspect.signature(fn).bind()
    except TypeError as exc:
        raise RecipeLoadError(f"{what} needs arguments ({exc}); {CONVENTION}") from exc
    launcher = _as_launcher(fn())
    if launcher is None:
        raise RecipeLoadError(f"{what} did not return a Launcher (nor a tuple holding one)")
    return launcher


def _find(module: ModuleType, name: str | None, source: str) -> tuple[Launcher, str]:
    if name is not None:
        if not hasattr(module, name):
            raise RecipeLoadError(f"recipe {source!r} has no attribute {name!r}")
        value = getattr(module, name)
        launcher = _as_launcher(value)
        if launcher is not None:
            return launcher, name
        if callable(value):
            return _call(value, f"{name}()"), f"{name}()"
        raise RecipeLoadError(f"recipe {source!r}: {name!r} is neither a Launcher nor a function returning one")
    found = [(k, v) for k, v in vars(module).items() if isinstance(v, Launcher)]
    if len(found) == 1:
        return found[0][1], found[0][0]
    if len(found) > 1:
        raise RecipeLoadError(f"recipe {source!r} holds {len(found)} Launchers ({', '.join(k for k, _ in found)}): "
                              f"name one, e.g. {source}:{found[0][0]}")
    for fn_name in ("recipe", "build"):
        fn = getattr(module, fn_name, None)
        if callable(fn):
            return _call(fn, f"{fn_name}()"), f"{fn_name}()"
    raise RecipeLoadError(f"recipe {source!r}: no Launcher found; sugar looks for {CONVENTION}")


def load_recipe(target: str) -> LoadedRecipe:
    """The recipe's Launcher (see the module doc), or `RecipeLoadError` naming what went wrong."""
    source, _, name = target.partition(":") if not os.path.exists(target) else (target, "", "")
    previous = os.environ.get(CHILD_ENV)
    os.environ[CHILD_ENV] = "1"
    try:
        module = _import(source)
        launcher, where = _find(module, name or None, source)
    except RecipeLoadError:
        raise
    except SugarError as exc:  # the recipe's own objects refused (a condition, an event option, ...)
        raise RecipeLoadError(f"recipe {source!r}: {_origin(exc)}{type(exc).__name__}: {exc}") from exc
    except Exception as exc:
        raise RecipeLoadError(f"recipe {source!r} raised {_origin(exc)}{type(exc).__name__}: {exc}") from exc
    finally:
        if previous is None:
            os.environ.pop(CHILD_ENV, None)
        else:
            os.environ[CHILD_ENV] = previous
    return LoadedRecipe(launcher, module, source, where)


def _origin(exc: BaseException) -> str:
    """``recipe.py:12: `` for the innermost frame of the recipe's own code (not Sugar's) in the traceback."""
    import ros_sugar

    sugar = (str(Path(ros_sugar.__file__).parent), str(Path(__file__).parents[1]))
    frames = traceback.extract_tb(exc.__traceback__)
    own = [f for f in frames if not f.filename.startswith(sugar) and not f.filename.startswith("<")]
    if not own:
        return ""
    frame = own[-1]
    return f"{Path(frame.filename).name}:{frame.lineno}: "
