"""How a subcommand ends: its exit code, and cosim's errors as one readable paragraph.

Exit codes: 0 ok; 1 the simulation or validation found a problem; 2 bad usage or an
unreadable input file; 3 an FMU cannot be loaded on this machine; 130 interrupted.
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

from ..errors import CosimError

__all__ = ["execute"]


def execute(fn: Any, args: argparse.Namespace) -> int:
    """Run a subcommand, turning cosim's errors into one paragraph and an exit code."""
    try:
        code: int = fn()
        return code
    except CosimError as e:
        if args.debug:
            raise
        print(f"cosim: error: {e}", file=sys.stderr)
        return e.exit_code
    except KeyboardInterrupt:
        print("cosim: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # the reader of our output went away (`cosim inspect X | head`)
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except Exception as e:  # an internal error: say so, and how to see more
        if args.debug:
            raise
        print(
            f"cosim: internal error: {type(e).__name__}: {e}. This is a bug in cosim; rerun "
            "with --debug for the traceback and report it.",
            file=sys.stderr,
        )
        return 1
