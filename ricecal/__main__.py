"""``python -m ricecal``: the same as the ``ricecal`` command."""

from ricecal.cli import main

raise SystemExit(main())
