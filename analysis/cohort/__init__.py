"""Synthetic TUG cohort mirroring McGrath, Fineman & Stirling 2018 (paper sec. 3.1-3.4).

Physical world (subjects, motion, bones, skin markers, strapped IMU housings with
soft-tissue artefact): ``world.py`` (public API), ``anthropometry.py``, ``tug.py``,
``body.py``, ``soft_tissue.py``; knobs in ``params/cohort_world.yaml``. Instruments
(Vicon, IMU, magnetic field, fusion, faults): ``vicon.py``, ``imu.py``, ``magfield.py``,
``fusion.py``, ``faults.py``; one recording in memory: ``recording.py``; files, manifest and
the command line (``python -m analysis.cohort``): ``generate.py``.
"""

__all__ = []
