"""Parameter studies: many seeded runs of a scenario, on Dask, into SQLite, with a success-rate report.

Modules: :mod:`~roverarm_drake.study.spec` (the typed spec), :mod:`~roverarm_drake.study.sampling`
(draws and dotted-path overrides), :mod:`~roverarm_drake.study.reaching` (random reaching tasks),
:mod:`~roverarm_drake.study.runner` (one run and its row), :mod:`~roverarm_drake.study.store`
(SQLite results), :mod:`~roverarm_drake.study.engine` (Dask), :mod:`~roverarm_drake.study.child`
(the run process a worker hands its runs to), :mod:`~roverarm_drake.study.report`
(tables and plots) and :mod:`~roverarm_drake.study.cli` (``roverarm-drake sweep``).
"""
