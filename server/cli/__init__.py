"""The ``motiontune`` command line (product spec section 5; optimize-batch and --workers: issue 12).

One module per command, each with ``register(sub)`` (its parser) and its ``cmd_*`` function; ``_common``
holds what they share (the usage error, the input loaders, the output's unit system, strict JSON) and
``_search`` the optimiser's options. ``python -m server.cli`` runs :func:`main` (``__main__.py``).

Exit status 0 on success, 2 on bad input with a one-line message on stderr; never a traceback
for a user error.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
from collections.abc import Sequence

from ._common import Parser, UsageError, command_line

__all__ = ["main", "build_parser", "UsageError"]


def build_parser() -> argparse.ArgumentParser:
    from ..live.cli import register as register_live
    from . import drive, fidelity, group, omct, optimize, optimize_batch, serve, tradeoff

    p = Parser(prog="motiontune", description="Motion-cueing parameter tuning for flight simulators.")
    sub = p.add_subparsers(dest="cmd", required=True, parser_class=Parser)
    serve.register(sub)
    register_live(sub)                                   # live, base-emulator (server/live/cli.py)
    for mod in (drive, optimize, optimize_batch, group, tradeoff, omct, fidelity):
        mod.register(sub)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    try:
        args = build_parser().parse_args(argv)
        args.command_line = command_line(argv)
        with contextlib.ExitStack() as cleanup:  # a Dask cluster started for the command closes with it
            args.cleanup = cleanup
            return int(args.func(args))
    except UsageError as e:
        sys.stderr.write(str(e).splitlines()[0] + "\n")
        return 2
    except KeyboardInterrupt:
        sys.stderr.write("interrupted\n")
        return 130
    except BrokenPipeError:  # stdout closed early (e.g. `| head`): not an error worth a traceback
        try:
            sys.stdout = open(os.devnull, "w")  # noqa: SIM115 - keep the interpreter's final flush quiet
        except OSError:
            pass
        return 141
