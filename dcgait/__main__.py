"""``python -m dcgait <job> [overrides]`` (see :mod:`dcgait.cli`)."""

from dcgait.cli import main

raise SystemExit(main())
