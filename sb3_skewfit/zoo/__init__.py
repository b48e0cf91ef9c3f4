"""The application: the ``sb3_skewfit`` command line over rl_zoo3, and what it runs.

- :mod:`~sb3_skewfit.zoo.cli`: the commands (``train``, ``enjoy``, ``sweep``, ``record-video``,
  ``oracle``, ``plot``);
- :mod:`~sb3_skewfit.zoo.config`: the bundled zoo configs, their variants, resolved into plain
  rl_zoo3 configs;
- :mod:`~sb3_skewfit.zoo.exp_manager`: :class:`~sb3_skewfit.zoo.exp_manager.SkewFitExperimentManager`,
  rl_zoo3's ExperimentManager for these runs;
- :mod:`~sb3_skewfit.zoo._zoo_compat`: every reach into rl_zoo3 beyond its documented use;
- :mod:`~sb3_skewfit.zoo.resume`: which save ``-i`` resumes from;
- :mod:`~sb3_skewfit.zoo.sweep`: sweeps of ``train`` runs (locally or on Ray);
- :mod:`~sb3_skewfit.zoo.video`, :mod:`~sb3_skewfit.zoo.plotting`,
  :mod:`~sb3_skewfit.zoo.oracle_command`: videos, learning curves, the oracle command.

The library (everything else in :mod:`sb3_skewfit`) imports nothing from here
(``tools/import_graph.py`` checks it).
"""
