"""``python -m server.cli``: the ``motiontune`` command."""

from server.cli import main

raise SystemExit(main())
