"""The ``hystcomp`` command line: thin commands over the library's functions.

Every command has ``--help``; bad arguments or unreadable files exit with code 2
and a one-line message on stderr.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from . import __version__
from ._errors import HystcompError


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, exit code 2
        self.exit(2, f"{self.prog}: error: {message}\n")


def _cmd_example(args: argparse.Namespace) -> int:
    """Simulate seed 002's P-I model over a decaying triangle and invert it."""
    from ._operators import PrandtlIshlinskii

    H = PrandtlIshlinskii.exponential(
        n=8, rho=0.0919, lam=0.0211, delta=-6.2904, k=1.0, g0=0.7938, g1=0.0295
    )
    a = args.amplitude
    ramp = np.linspace(0.0, a, 501)
    cycle = np.concatenate([ramp, ramp[::-1][1:], -ramp[1:], -ramp[::-1][1:]])
    u = np.concatenate([cycle, cycle])  # two cycles of a triangle from 0
    v = H.simulate(u)
    back = H.inverse().simulate(v)
    n = cycle.size
    up, down = v[n : n + 501], v[n + 500 : n + 1001][::-1]  # 2nd cycle: rise to +a, fall to 0
    span = v.max() - v.min()
    print(f"hystcomp {__version__}: seed 002 P-I model, n = {H.n} plays, triangle +-{a:g} V")
    print(f"  output {v.min():+.4f} .. {v.max():+.4f} (range {span:.4f})")
    print(f"  loop width at equal input: {100 * np.abs(down - up).max() / span:.2f} % of range")
    print(f"  exact inverse: max |H^-1[H[u]] - u| = {np.abs(back - u).max():.2e} V")
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="hystcomp", description=__doc__.splitlines()[0])
    p.add_argument("--version", action="version", version=f"hystcomp {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    ex = sub.add_parser("example", help="simulate seed 002's P-I model and its exact inverse")
    ex.add_argument("--amplitude", type=float, default=2.0, help="triangle amplitude in V")
    ex.set_defaults(func=_cmd_example)
    return p


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 0
    try:
        return int(args.func(args) or 0)
    except (HystcompError, OSError, ValueError) as exc:
        print(f"hystcomp {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
