"""slumplab's lab-data store: unit-aware tables, bundled data packages, safe ingestion.

Public entry points::

    from labdata import open_store
    from labdata.ingest import ingest
    store = open_store()            # bundled packages + $SLUMPLAB_STORE (or a path)
    store.experiments()             # one row per experiment (pint-pandas columns)
    store.release(exp_id)           # Release record; .h0_model is the h0 a simulation uses
    store.measurements(exp_id)      # {"perimeter"|"profile"|"front": DataFrame}, present ones
    store.check()                   # ConsistencyWarning list (e.g. A stated vs implied by M)
    ingest(path, store_dir)         # validate everything, then write atomically

Modules: :mod:`labdata.units` (the one pint registry), :mod:`labdata.nomenclature`
(canonical columns), :mod:`labdata.tables` (two-row-header CSV I/O), :mod:`labdata.checks`,
:mod:`labdata.store`, :mod:`labdata.ingest`, :mod:`labdata.txn`.  This package never imports
``model``, ``validation`` or ``reports``.
"""

from .checks import ConsistencyWarning, model_h0
from .ingest import IngestError, IngestResult  # not ``ingest``: it would hide the module
from .records import Release
from .store import Store, open_store
from .tables import Problem, TableError, read_table, write_table

__all__ = ["open_store", "Store", "Release", "IngestError", "IngestResult",
           "ConsistencyWarning", "model_h0", "Problem", "TableError", "read_table", "write_table"]
