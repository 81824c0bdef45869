"""``python -m plantrl.cli``: the same as the ``plantrl`` command."""

from plantrl.cli import main

raise SystemExit(main())
