"""``python -m hystcomp``: the command line."""

from .cli import main

raise SystemExit(main())
