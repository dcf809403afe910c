"""The study: the paper's fault scenarios and the 49-combination extension, on Dask."""
