"""Helpers of the tests of every package (imports every project package; none imports it).

Modules: ``scenarios`` (short warm ``Scenario`` objects and the tests' short upper horizon),
``scenario_files`` (short warm scenarios as YAML files), ``recorded_qps`` (the QPs of one
hierarchical loop), ``closed_loop_bags`` (bags of pure closed loops), ``bag_probe`` (how far a
recorder has got), ``executors`` (real nodes on one executor), ``launcher_process``
(``scripts/graph`` as a child process), ``answering_reader`` (the replay tests' reader process).
"""
