"""Parameter studies: many seeded runs of a scenario, on Dask, into SQLite, with a success-rate report.

Modules: :mod:`~roverarm_drake.apps.study.spec` (the typed spec), :mod:`~roverarm_drake.apps.study.sampling`
(draws and dotted-path overrides), :mod:`~roverarm_drake.apps.study.reaching` (random reaching tasks),
:mod:`~roverarm_drake.apps.study.runner` (one run and its row), :mod:`~roverarm_drake.apps.study.store`
(SQLite results), :mod:`~roverarm_drake.apps.study.engine` (Dask), :mod:`~roverarm_drake.apps.study.child`
(the run process a worker hands its runs to), :mod:`~roverarm_drake.apps.study.report`
(tables and plots) and :mod:`~roverarm_drake.apps.study.cli` (``roverarm-drake sweep``).
"""
