"""``gimbalstab report DIR``: rebuild a directory's page from its files, whichever command wrote it."""

from __future__ import annotations

from pathlib import Path

from gimbalstab.errors import ReportError
from gimbalstab.report.compare_html import write_comparison_report
from gimbalstab.report.design_html import write_design_report
from gimbalstab.report.html import write_reproduction_report
from gimbalstab.report.study_html import write_study_report
from gimbalstab.report.sweep_html import write_sweep_report
from gimbalstab.report.tradeoff_html import write_tradeoff_report

#: The file that says which command wrote a directory, and the page builder for it. A sweep's
#: directory holds a summary.json too, so its manifest.json or results.parquet is looked for first.
KINDS = {
    "manifest.json": write_sweep_report,
    "results.parquet": write_sweep_report,
    "summary.json": write_reproduction_report,
    "compare.json": write_comparison_report,
    "tradeoff.json": write_tradeoff_report,
    "study.json": write_study_report,
    "design.json": write_design_report,
}


def write_report(directory: Path) -> Path:
    """Rebuild ``report.html`` in a directory written by ``reproduce``, ``compare``, ``tradeoff``, ``study friction``, ``sweep`` or ``report --design``.

    Which command wrote it is told by its files (:data:`KINDS`), the first found in that order.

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
        f"{directory / 'summary.json'}: file not found, nor compare.json, tradeoff.json, study.json, manifest.json or design.json: "
        "the directory holds no reproduction, comparison, trade-off, study, sweep or design to report"
    )
