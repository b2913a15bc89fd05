"""Datasets: scenario sweeps (``sweep``) run by executors (``executors``: local processes,
``dask_executor``: a dask.distributed cluster) into folders or fsspec URLs (``storage``)."""
