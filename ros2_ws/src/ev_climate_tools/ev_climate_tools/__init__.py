"""The paper's case study and its analysis, built on ev_climate_bag (bags) and the graph.

Modules: ``case_study`` (run-case-study CLI: every controller's graph, recorded, analysed),
``graph`` (the nodes of one run), ``trajectory`` (a run's bag -> arrays), ``metrics``
(door-opening metrics), ``report`` (report.md, report CLI), ``readme_tables`` (the documented results tables), ``figures``,
``bench`` + ``bench_graph`` (real-time benchmark), ``soak`` (long-run check), ``usage``
(the CLI error), ``commands`` (the table the scripts/ commands are generated from).
"""
