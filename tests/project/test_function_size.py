"""Functions a reader can hold: no function or method in the package is longer
than ``LIMIT`` lines of code.

How a function's lines are counted (``code_lines``): the physical lines from its
``def`` line to its last line (decorators not included) that carry at least one
token of code (Python's ``tokenize``), so blank lines and lines holding only a
comment do not count, and a string that spans several lines counts every line
it spans. The lines of docstrings, the
function's own and those of the functions and classes nested in it, do not
count. A nested function counts in its parent and is measured on its own too.
"""

from __future__ import annotations

import ast
import io
import textwrap
import tokenize
from pathlib import Path

import hystcomp

PACKAGE = Path(hystcomp.__file__).parent
LIMIT = 80
_NOT_CODE = {
    tokenize.COMMENT,
    tokenize.NL,
    tokenize.NEWLINE,
    tokenize.INDENT,
    tokenize.DEDENT,
    tokenize.ENCODING,
    tokenize.ENDMARKER,
}
_FUNCTIONS = (ast.FunctionDef, ast.AsyncFunctionDef)
_SCOPES = (*_FUNCTIONS, ast.ClassDef, ast.Module)


def _lines_with_code(source: str) -> set[int]:
    """The line numbers (1-based) on which a token of code starts, ends or runs."""
    lines: set[int] = set()
    for tok in tokenize.generate_tokens(io.StringIO(source).readline):
        if tok.type not in _NOT_CODE:
            lines.update(range(tok.start[0], tok.end[0] + 1))
    return lines


def _docstring_lines(tree: ast.AST) -> set[int]:
    """The lines of every docstring (of the module, a class or a function) in ``tree``."""
    lines: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, _SCOPES) and node.body:
            first = node.body[0]
            if (
                isinstance(first, ast.Expr)
                and isinstance(first.value, ast.Constant)
                and isinstance(first.value.value, str)
            ):
                lines.update(range(first.lineno, first.end_lineno + 1))
    return lines


def code_lines(source: str) -> list[tuple[str, int, int]]:
    """``(qualified name, def line, lines of code)`` of every function in ``source``."""
    tree = ast.parse(source)
    code = _lines_with_code(source) - _docstring_lines(tree)
    found: list[tuple[str, int, int]] = []

    def visit(node: ast.AST, prefix: str) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (*_FUNCTIONS, ast.ClassDef)):
                name = f"{prefix}{child.name}"
                if isinstance(child, _FUNCTIONS):
                    span = range(child.lineno, child.end_lineno + 1)
                    found.append((name, child.lineno, len(code.intersection(span))))
                visit(child, name + ".")
            else:
                visit(child, prefix)

    visit(tree, "")
    return found


def test_the_count_skips_docstrings_comments_and_blank_lines():
    source = textwrap.dedent(
        '''
        @decorator
        def outer(a,
                  b):
            """Docstring,
            on two lines."""
            # a comment

            text = """a string
            on three
            lines"""

            def inner():
                """Inner docstring."""
                return 1  # trailing comment

            return (a +
                    b)

        class K:
            """Class docstring."""

            def method(self):
                pass
        '''
    )
    assert code_lines(source) == [
        # def (2 lines), text (3), def inner, return 1, return (2)
        ("outer", 3, 9),
        ("outer.inner", 13, 2),
        ("K.method", 23, 2),
    ]


def test_no_function_is_longer_than_a_reader_can_hold():
    offenders = []
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(PACKAGE.parent)
        for name, line, count in code_lines(path.read_text(encoding="utf-8")):
            if count > LIMIT:
                offenders.append(f"{rel}:{line} {name}: {count} lines of code")
    assert not offenders, f"functions over {LIMIT} lines of code:\n" + "\n".join(offenders)
