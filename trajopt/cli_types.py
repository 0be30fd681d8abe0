"""Shared pieces of the command lines (``python -m trajopt``, ``python -m validate``):
argparse that reports bad input as one line (exit code 2) and argument types that reject
NaN, infinities and out-of-range numbers with a message naming what is allowed."""
from __future__ import annotations

import argparse
import math

EXIT_OK, EXIT_FAILED, EXIT_USAGE = 0, 1, 2


class UsageError(ValueError):
    """Bad input from the user: printed as one line, exit code 2."""


class Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors raise UsageError instead of printing usage and exiting."""

    def error(self, message):
        raise UsageError(message)


def finite(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite number")
    return value


def positive(text: str) -> float:
    value = finite(text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"must be positive, got {text}")
    return value


def node_count(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if value < 2:
        raise argparse.ArgumentTypeError(f"nodes must be at least 2, got {value}")
    return value


def name_list(allowed, what: str):
    """argparse type: a comma list of names, each one of ``allowed`` (the error names them)."""
    allowed = list(allowed)

    def parse(text: str) -> list[str]:
        names = [t.strip() for t in text.split(",") if t.strip()]
        bad = [n for n in names if n not in allowed] or ([] if names else [text])
        if bad:
            raise argparse.ArgumentTypeError(f"unknown {what} {bad[0]!r}; allowed: {', '.join(allowed)}")
        return names
    return parse
