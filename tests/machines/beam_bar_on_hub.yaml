# A textbook case for tests: a 1 m steel bar of 200 beam elements (its top mode near 10 MHz,
# its first near 25 Hz on this hub) tied by a patch link of 2e9 N m/rad to a hub bolted to a
# clamped base.
name: a 1 m bar of 200 beam elements on a clamped hub
frequency: { start_hz: 5, stop_hz: 2000, lines: 100 }
modal_damping: 0.02
substructures:
  - name: base
    fe:
      material: steel
      boxes:
        - { origin: [-0.05, -0.05, -0.05], size: [0.1, 0.1, 0.05], divisions: [2, 2, 1] }
      fixed:
        - { min: [-0.05, -0.05, -0.05], max: [0.05, 0.05, -0.05] }
    modes: { up_to_hz: 20000, residual: true }
  - name: bar
    fe:
      material: steel
      boxes:
        - { origin: [-0.05, -0.05, 0], size: [0.1, 0.1, 0.05], divisions: [2, 2, 1] }
      beams:
        - { name: bar, from: [0, 0, 0.05], to: [0, 0, 1.05], elements: 200, diameter: 0.05, material: steel }
      links:
        - { beam: bar, end: start, region: { min: [-0.05, -0.05, 0.05], max: [0.05, 0.05, 0.05] }, stiffness: 1.0e10, rotational_stiffness: 2.0e9 }
    modes: { up_to_hz: 3000, residual: true }
axes: []
kinematics:
  - { substructure: base }
  - { substructure: bar, parent: base }
points:
  - { name: tip, substructure: bar, near: { at: [0, 0, 1.05], tolerance: 0.001 } }
contacts:
  - name: bolts
    carriage: { substructure: bar, region: { min: [-0.05, -0.05, 0], max: [0.05, 0.05, 0] } }
    track: { substructure: base, region: { min: [-0.05, -0.05, 0], max: [0.05, 0.05, 0] } }
    window: { min: [-0.05, -0.05, 0], max: [0.05, 0.05, 0] }
    dofs: 6
    joint: { directions: [{ stiffness: 1e12 }, { stiffness: 1e12 }, { stiffness: 1e12 }, { stiffness: 1e11 }, { stiffness: 1e11 }, { stiffness: 1e11 }] }
outputs:
  - { name: tip, point: tip, directions: [x, y] }
positions:
  list: [{}]
