"""Datasets: scenario sweeps (``sweep``: scenarios, manifest, resume) of single runs (``runs``)
handed to executors (``executors``: local processes, ``dask_executor``: a dask.distributed
cluster) into folders or fsspec URLs (``storage``), one sweep per output at a time (``lock``)."""
