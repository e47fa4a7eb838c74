"""The report on a Dask cluster (``localillum report --workers N | --scheduler ADDRESS``).

- :mod:`~comparison.distributed.cluster`: the client (:func:`run_distributed_report`): the cluster, the futures,
  then the in-process pass that writes the site;
- :mod:`~comparison.distributed.tasks`: the tasks (references, sweep chunks, finish, stability
  studies, global models), without Dask;
- :mod:`~comparison.distributed.task_graph`: which tasks a report still needs, without Dask.

Dask loads with :mod:`~comparison.distributed.cluster` only (``docs/distributed.md``).
"""
