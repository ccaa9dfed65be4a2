# A textbook case for tests: a clamped steel bar, 1 m x 50 mm x 50 mm, in two substructures
# joined at x = 0.5 m by a 6-direction joint of 1e14 N/m (N m/rad), stiff enough to stand for a
# bonded cut. Tests replace the stiffness and the divisions.
name: clamped bar in two halves
frequency: { start_hz: 5, stop_hz: 5000, lines: 200 }
modal_damping: 0.02
substructures:
  - name: root_half
    fe:
      material: steel
      boxes:
        - { origin: [0, 0, 0], size: [0.5, 0.05, 0.05], divisions: [10, 1, 1] }
      fixed:
        - { min: [0, 0, 0], max: [0, 0.05, 0.05] }
    modes: { up_to_hz: 20000, residual: true }
  - name: tip_half
    fe:
      material: steel
      boxes:
        - { origin: [0.5, 0, 0], size: [0.5, 0.05, 0.05], divisions: [10, 1, 1] }
    modes: { up_to_hz: 20000, residual: true }
axes: []
kinematics:
  - { substructure: root_half }
  - { substructure: tip_half, parent: root_half }
points:
  - { name: tip, substructure: tip_half, near: { at: [1.0, 0.05, 0.05], tolerance: 0.001 } }
contacts:
  - name: cut
    carriage: { substructure: tip_half, region: { min: [0.5, 0, 0], max: [0.5, 0.05, 0.05] } }
    track: { substructure: root_half, region: { min: [0.5, 0, 0], max: [0.5, 0.05, 0.05] } }
    window: { min: [0.5, 0, 0], max: [0.5, 0.05, 0.05] }
    dofs: 6
    joint:
      directions:
        - { stiffness: 1.0e14 }
        - { stiffness: 1.0e14 }
        - { stiffness: 1.0e14 }
        - { stiffness: 1.0e14 }
        - { stiffness: 1.0e14 }
        - { stiffness: 1.0e14 }
outputs:
  - { name: tip, point: tip, directions: [x, y, z] }
positions:
  list: [{}]
