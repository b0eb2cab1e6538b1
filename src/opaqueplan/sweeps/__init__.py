"""Sweeps: many solves over parameter axes, on a local pool or a Dask cluster, and their report.

``spec`` reads sweep files and expands them into cases, ``case`` runs one
case in a child process, ``results`` keeps the records, ``run`` drives the
executor, ``report`` draws the tables and plots. See docs/sweeps.md.
"""
