"""Figures, tables and summaries: the reproduction of the paper's Sec. V."""

from gimbalstab.report.pipeline import PAPER_CLAIMS, Reproduction, reproduce, write_reproduction

__all__ = ["PAPER_CLAIMS", "Reproduction", "reproduce", "write_reproduction"]
