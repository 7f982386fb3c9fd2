"""Measured-data formats: read them into a :class:`pinid.trial.Trial`, write trials in them.

- :mod:`pinid.io.moore` reads a trial folder of the Moore, Hnat & van den Bogert (2015)
  perturbed-walking data set (``mocap-NNN.txt``, ``record-NNN.txt``, ``meta-NNN.yml``);
  :mod:`pinid.io.moore_files` parses and checks the three files.
- :mod:`pinid.io.moore_export` writes any pinid trial, synthetic ones included, as such a folder.
- :mod:`pinid.io.moore_cli` holds ``pinid import moore`` and ``pinid export moore``.
"""
