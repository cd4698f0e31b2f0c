"""``python -m covray``: the ``covray`` command (covray.cli)."""

from covray.cli import main

raise SystemExit(main())
