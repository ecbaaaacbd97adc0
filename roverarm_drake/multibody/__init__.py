"""The MultibodyPlant variant: a physical rover with wheels, contact and the scenario's drive.

- :mod:`~roverarm_drake.scenario.multibody_config` (outside this package, so the schema need not import it):
  the scenario's optional ``multibody:`` section.
- :mod:`~roverarm_drake.multibody.model`: SDFormat text generated from the geometry and the config.
- :mod:`~roverarm_drake.multibody.sdf`: the SDFormat pieces every rover shares.
- :mod:`~roverarm_drake.multibody.bases`: one module a drive model (chassis, wheels, casters,
  checks, wheel set-points), found by the drive's class name.
- :mod:`~roverarm_drake.multibody.plant`: the plant block (a Diagram around a MultibodyPlant
  with the kinematic plant's ports) and the full multibody diagram.
"""
