"""CLI subcommands of the experiments package (campaign, sweep, report)."""

from __future__ import annotations

import argparse
from typing import Any


def add_commands(sub: Any) -> None:
    """Register the experiment subcommands on the CLI's subparsers."""
    del sub


__all__ = ["add_commands", "argparse"]
