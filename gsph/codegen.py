"""The 2D and 3D kernel modules, written from one template each.

A compiled kernel must know its dimension when numba compiles it: a loop
``for c in range(dim)`` over two or three components stays a loop (and
sums in another order than the terms written out), and a component that a
2D loop never uses still costs it.  So each kernel is written once, as a
template ``gsph/templates/<name>.py.in``, and this module writes the
modules ``gsph/generated/<name>2.py`` and ``<name>3.py`` from it, with
every component written out.
The generated modules are checked in (they are what runs, and what a
reader debugs); ``python -m gsph.codegen`` writes them anew after an edit
of a template, and ``python -m gsph.codegen --check`` (a test) fails where
they differ from their templates.

The template language is Python with two additions:

- ``${expr}`` anywhere on a line is replaced by the value of ``expr``
  (Python), evaluated with ``D`` (the dimension), ``X = "xyz"[:D]``, the
  loop variables of the enclosing directives and the helpers below.
- a directive ``#: for c`` (every component), ``#: for a, b`` (every pair),
  ``#: for a <= b`` (the pairs of a symmetric tensor, row by row) or
  ``#: for a < b`` (those off the diagonal), ``#: for NAME in EXPR``
  (any name over a Python range in ``D``, e.g. the ``D + 1`` entries of
  the linear basis), or
  ``#: if EXPR``, at the end of a line applies to that line; alone on a
  line it opens a block that ``#: end`` closes.  Inside a loop ``x`` is
  ``X[c]`` (and ``xa``, ``xb`` for ``a``, ``b``; ``xd`` for a loop over ``d``).

Helpers, each joining a format string (an f-string over the same names)
over the components: ``each(fmt)`` joins with ", ", ``plus(fmt)`` with
" + " (``over="d"``: an index ``d`` inside a loop over ``c``),
``pairs(fmt)`` over every pair, ``upper(fmt)`` over ``a <= b``;
``sym(a, b)`` is the index pair of a symmetric tensor's stored entry.
"""
from __future__ import annotations

import os
import re
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
TEMPLATES = os.path.join(HERE, "templates")
GENERATED = os.path.join(HERE, "generated")
DIMS = (2, 3)
_DIRECTIVE = re.compile(r"^(?P<code>.*?)\s*#:\s*(?P<what>.+?)\s*$")


def _loops(spec: str, D: int):
    """The bindings of one ``for`` directive."""
    X = "xyz"[:D]
    m = re.match(r"^(\w+)\s+in\s+(.+)$", spec)
    if m:                                     # any name over any range
        return [{m.group(1): k} for k in eval(m.group(2), {"D": D})]
    spec = spec.replace(" ", "")
    if spec.isidentifier():                   # one index: c, with x = X[c]
        letter = "x" if spec == "c" else "x" + spec
        return [{spec: c, letter: X[c]} for c in range(D)]
    pairs = [(a, b) for a in range(D) for b in range(D)]
    if spec == "a<=b":
        pairs = [(a, b) for a, b in pairs if a <= b]
    elif spec == "a<b":
        pairs = [(a, b) for a, b in pairs if a < b]
    elif spec != "a,b":
        raise ValueError(f"unknown loop '{spec}'")
    return [{"a": a, "b": b, "xa": X[a], "xb": X[b]} for a, b in pairs]


def _helpers(env: dict) -> dict:
    D = env["D"]

    def fmt(f, binding):
        return eval("f" + repr(f), {**env, **helpers, **binding})

    def join(f, spec, sep):
        return sep.join(fmt(f, b) for b in _loops(spec, D))

    helpers = {
        "each": lambda f, over="c", sep=", ": join(f, over, sep),
        "plus": lambda f, over="c": join(f, over, " + "),
        "pairs": lambda f, sep=", ": join(f, "a, b", sep),
        "upper": lambda f, sep=", ": join(f, "a <= b", sep),
        "sym": lambda a, b: f"{min(a, b)}{max(a, b)}",
    }
    return helpers


def _substitute(line: str, env: dict) -> str:
    """Replace each ``${expr}`` (braces balanced inside) by its value."""
    out, i = [], 0
    while True:
        k = line.find("${", i)
        if k < 0:
            out.append(line[i:])
            return "".join(out)
        out.append(line[i:k])
        depth, j = 1, k + 2
        while depth:
            if j >= len(line):
                raise ValueError(f"unclosed ${{ in: {line.strip()}")
            depth += {"{": 1, "}": -1}.get(line[j], 0)
            j += 1
        scope = {**env, **_helpers(env)}
        out.append(str(eval(line[k + 2:j - 1], scope)))
        i = j


def _expand(lines: list[str], env: dict) -> list[str]:
    """The lines of a template (or of a block) for one set of bindings."""
    out, i = [], 0
    while i < len(lines):
        line = lines[i]
        m = _DIRECTIVE.match(line)
        if m is None:
            out.append(_substitute(line, env))
            i += 1
            continue
        code, what = m.group("code"), m.group("what")
        if code.strip():                      # a directive of this line only
            body, i = [code + "\n"], i + 1
        else:                                 # a block up to its #: end
            body, i = _block(lines, i + 1)
        if what.startswith("for "):
            for binding in _loops(what[4:], env["D"]):
                out += _expand(body, {**env, **binding})
        elif what.startswith("if "):
            if eval(what[3:], {**env, **_helpers(env)}):
                out += _expand(body, env)
        else:
            raise ValueError(f"unknown directive '#: {what}'")
    return out


def _block(lines: list[str], i: int):
    """The lines of a block opened before line ``i``, and the line after
    its ``#: end`` (blocks nest)."""
    depth, start = 1, i
    while i < len(lines):
        m = _DIRECTIVE.match(lines[i])
        if m and not m.group("code").strip():
            depth += -1 if m.group("what") == "end" else 1
            if depth == 0:
                return lines[start:i], i + 1
        i += 1
    raise ValueError("a block without its '#: end'")


def render(template: str, D: int, name: str) -> str:
    """The module of dimension ``D`` from the template's text."""
    lines = template.splitlines(keepends=True)
    head = (f"# Generated by gsph.codegen from gsph/templates/{name} for D = {D}:\n"
            f"# edit the template, then run `python -m gsph.codegen`.\n")
    return head + "".join(_expand(lines, {"D": D, "X": "xyz"[:D]}))


def outputs() -> dict[str, str]:
    """Every generated module's path and text."""
    out = {os.path.join(GENERATED, "__init__.py"):
           '"""The 2D and 3D kernel modules written by :mod:`gsph.codegen`."""\n'}
    for name in sorted(os.listdir(TEMPLATES)):
        if not name.endswith(".py.in"):
            continue
        with open(os.path.join(TEMPLATES, name)) as f:
            text = f.read()
        for D in DIMS:
            path = os.path.join(GENERATED, f"{name[:-6]}{D}.py")
            out[path] = render(text, D, name)
    return out


def stale() -> list[str]:
    """The generated modules that differ from their templates' output."""
    bad = []
    for path, text in outputs().items():
        try:
            with open(path) as f:
                same = f.read() == text
        except OSError:
            same = False
        if not same:
            bad.append(os.path.relpath(path, os.path.dirname(HERE)))
    return bad


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if "--check" in argv:
        bad = stale()
        for path in bad:
            print(f"{path} differs from its template: run python -m gsph.codegen")
        return 1 if bad else 0
    os.makedirs(GENERATED, exist_ok=True)
    for path, text in outputs().items():
        with open(path, "w") as f:
            f.write(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
