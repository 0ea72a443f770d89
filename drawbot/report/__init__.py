"""The offline HTML report of a run folder: ``write_report(run_dir) -> run_dir/report.html``.

``rundata`` reads the folder (tolerating absent files), ``timeline`` compacts the
snapshot timeline, ``plots`` draws the per-pen force/deviation/turn plots,
``sections`` and ``page`` assemble the page, ``wording`` puts results in words (the
printed run summary uses it too); ``report.css`` and ``report.js`` are inlined
into it.
"""

from drawbot.report.page import write_report

__all__ = ["write_report"]
