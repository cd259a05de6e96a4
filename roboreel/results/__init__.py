"""Results: read rollout records, compute cell statistics, write the paper's tables.

``aggregate_results(results_dir)`` re-aggregates a results folder (also
``python -m roboreel.results <results_dir>``); ``format_table_text`` prints a table.
"""

from roboreel.results.aggregate import aggregate_results
from roboreel.results.frame import read_records
from roboreel.results.stats import CellStats, cell_stats, wilson_interval
from roboreel.results.tables import format_table_text

__all__ = [
    "CellStats",
    "aggregate_results",
    "cell_stats",
    "format_table_text",
    "read_records",
    "wilson_interval",
]
