"""A small mutation-testing runner: one AST mutation at a time, a pytest subset per mutant.

Usage (from the repository root, ``PYTHONPATH=$PWD``)::

    python3 tools/mutate.py localillum/clipping.py --tests tests/localillum/test_clipping.py \
        tests/localillum/test_clipping_planes.py [--limit 80] [--seed 0] [--timeout 60] [--lines 40-123]

Mutations: comparison operators (< <= > >= == != swapped for their neighbours), arithmetic
operators (+ - * / swapped), numeric constants (+1 and -1; 0 and 1 also to each other), boolean
constants and ``not`` removed. Each mutant is written over the file (the original is restored in a
``finally`` and checked afterwards), the tests run with ``-x`` and a timeout; a mutant is *killed*
when pytest fails or times out, *survived* when it passes. Docstrings and ``__all__`` are skipped.
Survivors are printed with their line so that they can be judged equivalent or not.
Not part of CI: it runs the test subset once per mutant (docs/mutation-testing.md).
"""

from __future__ import annotations

import argparse
import ast
import random
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

COMPARE_SWAPS: dict[type, list[type]] = {
    ast.Lt: [ast.LtE, ast.Gt],
    ast.LtE: [ast.Lt, ast.GtE],
    ast.Gt: [ast.GtE, ast.Lt],
    ast.GtE: [ast.Gt, ast.LtE],
    ast.Eq: [ast.NotEq],
    ast.NotEq: [ast.Eq],
}
BINOP_SWAPS: dict[type, list[type]] = {
    ast.Add: [ast.Sub],
    ast.Sub: [ast.Add],
    ast.Mult: [ast.Div],
    ast.Div: [ast.Mult],
    ast.FloorDiv: [ast.Mult],
    ast.Mod: [ast.FloorDiv],
    ast.Pow: [ast.Mult],
}


@dataclass(frozen=True)
class Mutant:
    index: int  # position of the node in ast.walk order
    line: int
    description: str


def _docstring_nodes(tree: ast.AST) -> set[int]:
    skip: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            body = node.body
            if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
                skip.add(id(body[0].value))
        if isinstance(node, ast.Assign) and any(
            isinstance(t, ast.Name) and t.id == "__all__" for t in node.targets
        ):
            for sub in ast.walk(node.value):
                skip.add(id(sub))
    return skip


def _variants(node: ast.AST) -> list[tuple[str, object]]:
    """(description, replacement spec) for one node."""
    out: list[tuple[str, object]] = []
    if isinstance(node, ast.Compare):
        for k, op in enumerate(node.ops):
            for new in COMPARE_SWAPS.get(type(op), []):
                out.append((f"{type(op).__name__} -> {new.__name__}", ("compare", k, new)))
    elif isinstance(node, ast.BinOp):
        for new in BINOP_SWAPS.get(type(node.op), []):
            out.append((f"{type(node.op).__name__} -> {new.__name__}", ("binop", new)))
    elif isinstance(node, ast.Constant) and type(node.value) in (int, float):
        value = node.value
        for new_value in sorted(
            {value + 1, value - 1} | ({1} if value == 0 else set()) | ({0} if value == 1 else set())
        ):
            out.append((f"{value!r} -> {new_value!r}", ("const", new_value)))
    elif isinstance(node, ast.Constant) and isinstance(node.value, bool):
        out.append((f"{node.value} -> {not node.value}", ("const", not node.value)))
    elif isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.Not):
        out.append(("not x -> x", ("drop_not",)))
    return out


def enumerate_mutants(source: str, lines: tuple[int, int] | None) -> list[tuple[Mutant, object]]:
    tree = ast.parse(source)
    skip = _docstring_nodes(tree)
    result = []
    for index, node in enumerate(ast.walk(tree)):
        if id(node) in skip or not hasattr(node, "lineno"):
            continue
        if lines and not lines[0] <= node.lineno <= lines[1]:
            continue
        for description, spec in _variants(node):
            result.append((Mutant(index, node.lineno, description), spec))
    return result


class _Apply(ast.NodeTransformer):
    def __init__(self, index: int, spec: object) -> None:
        self.index, self.spec, self.counter = index, spec, -1
        self.order = {}

    def apply(self, tree: ast.AST) -> ast.AST:
        target = list(ast.walk(tree))[self.index]
        spec = self.spec
        assert isinstance(spec, tuple)
        if spec[0] == "compare":
            assert isinstance(target, ast.Compare)
            target.ops[spec[1]] = spec[2]()
        elif spec[0] == "binop":
            assert isinstance(target, ast.BinOp)
            target.op = spec[1]()
        elif spec[0] == "const":
            assert isinstance(target, ast.Constant)
            target.value = spec[1]
        elif spec[0] == "drop_not":
            assert isinstance(target, ast.UnaryOp)
            parent = next(n for n in ast.walk(tree) for f in ast.iter_fields(n) if _holds(f[1], target))
            _replace(parent, target, target.operand)
        return tree


def _holds(value: object, target: ast.AST) -> bool:
    return value is target or (isinstance(value, list) and any(v is target for v in value))


def _replace(parent: ast.AST, old: ast.AST, new: ast.AST) -> None:
    for name, value in ast.iter_fields(parent):
        if value is old:
            setattr(parent, name, new)
        elif isinstance(value, list):
            for i, v in enumerate(value):
                if v is old:
                    value[i] = new


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("file", type=Path)
    parser.add_argument("--tests", nargs="+", required=True)
    parser.add_argument("--limit", type=int, default=0, help="run a random sample of this many")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--timeout", type=float, default=120.0)
    parser.add_argument("--lines", default=None, help="only mutate lines A-B")
    args = parser.parse_args(argv)
    original = args.file.read_text()
    lines = tuple(int(x) for x in args.lines.split("-")) if args.lines else None
    mutants = enumerate_mutants(original, lines)  # type: ignore[arg-type]
    total = len(mutants)
    if args.limit and args.limit < total:
        mutants = sorted(
            random.Random(args.seed).sample(mutants, args.limit), key=lambda m: (m[0].line, m[0].index)
        )
    command = [
        sys.executable,
        "-m",
        "pytest",
        "-x",
        "-q",
        "-p",
        "no:cacheprovider",
        "-o",
        "addopts=",
        *args.tests,
    ]
    baseline = subprocess.run(command, capture_output=True, timeout=args.timeout * 3)
    if baseline.returncode != 0:
        print("the test subset fails on the unmutated code:\n" + baseline.stdout.decode()[-2000:])
        return 2
    killed, survivors = 0, []
    started = time.perf_counter()
    try:
        for mutant, spec in mutants:
            tree = _Apply(mutant.index, spec).apply(ast.parse(original))
            args.file.write_text(ast.unparse(tree) + "\n")
            try:
                run = subprocess.run(command, capture_output=True, timeout=args.timeout)
                dead = run.returncode != 0
            except subprocess.TimeoutExpired:
                dead = True
            killed += dead
            if not dead:
                survivors.append(mutant)
            print(f"{'killed ' if dead else 'SURVIVED'} line {mutant.line}: {mutant.description}", flush=True)
    finally:
        args.file.write_text(original)
    assert args.file.read_text() == original
    print(
        f"\n{args.file}: {killed}/{len(mutants)} killed ({total} mutants enumerated), "
        f"{time.perf_counter() - started:.0f} s"
    )
    source_lines = original.splitlines()
    for mutant in survivors:
        print(f"  survivor line {mutant.line}: {mutant.description}: {source_lines[mutant.line - 1].strip()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
