"""``gimbalstab report DIR``: rebuild a directory's page from its files, whichever command wrote it."""

from __future__ import annotations

from pathlib import Path

from gimbalstab.errors import ReportError
from gimbalstab.report.compare_html import write_comparison_report
from gimbalstab.report.html import write_reproduction_report
from gimbalstab.report.study_html import write_study_report
from gimbalstab.report.tradeoff_html import write_tradeoff_report

#: The JSON file that says which command wrote a directory, and the page builder for it.
KINDS = {
    "summary.json": write_reproduction_report,
    "compare.json": write_comparison_report,
    "tradeoff.json": write_tradeoff_report,
    "study.json": write_study_report,
}


def write_report(directory: Path) -> Path:
    """Rebuild ``report.html`` in a directory written by ``reproduce``, ``compare``, ``tradeoff`` or ``study friction``.

    Which command wrote it is told by its JSON file (:data:`KINDS`), the first found in that order.

    Raises
    ------
    ReportError
        Naming the directory, or the first missing or malformed file in it.
    """
    if not directory.is_dir():
        raise ReportError(f"{directory}: not a directory")
    for name, build in KINDS.items():
        if (directory / name).exists():
            return build(directory)
    raise ReportError(
        f"{directory / 'summary.json'}: file not found, nor compare.json, tradeoff.json or study.json: "
        "the directory holds no reproduction, comparison, trade-off or study to report"
    )
