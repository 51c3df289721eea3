"""``gimbalstab report DIR``: rebuild a directory's page from its files, whichever command wrote it."""

from __future__ import annotations

from pathlib import Path

from gimbalstab.errors import ReportError
from gimbalstab.report.compare_html import write_comparison_report
from gimbalstab.report.html import write_reproduction_report


def write_report(directory: Path) -> Path:
    """Rebuild ``report.html`` in a ``reproduce`` (``summary.json``) or ``compare`` (``compare.json``) directory.

    Raises
    ------
    ReportError
        Naming the directory, or the first missing or malformed file in it.
    """
    if not directory.is_dir():
        raise ReportError(f"{directory}: not a directory")
    if (directory / "compare.json").exists() and not (directory / "summary.json").exists():
        return write_comparison_report(directory)
    if not (directory / "summary.json").exists():
        raise ReportError(
            f"{directory / 'summary.json'}: file not found, nor compare.json: "
            "the directory holds no reproduction or comparison to report"
        )
    return write_reproduction_report(directory)
