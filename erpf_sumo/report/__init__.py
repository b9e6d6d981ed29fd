"""Figures and ``report.md`` from a sweep's result store.

- :mod:`.tables`  per scenario x controller statistics, beside the paper's numbers
- :mod:`.paper`   the paper's own numbers (``erpf_sumo/data/paper_results.json``)
- :mod:`.figures` one function per figure (matplotlib, no pyplot state)
- :mod:`.build`   :func:`build_report`, which writes the PNGs and ``report.md``
- :mod:`.cli`     ``erpf-sumo report DIR``
"""

from __future__ import annotations


def build_report(*args, **kwargs):
    """See :func:`erpf_sumo.report.build.build_report`."""
    from erpf_sumo.report.build import build_report as _build

    return _build(*args, **kwargs)
