# yaml-language-server: $schema=../../schemas/machine.schema.json
#
# A gantry: a cross-beam travelling in Y on two columns bolted to a bed (a closed loop:
# bed – left column – beam – right column – bed), a carriage in X on the beam and a ram in Z in
# the carriage. The workpiece sits on the bed. Frames: X along the beam, Y along the columns'
# rails, Z up; metres, Hz.
name: gantry
frequency: { start_hz: 5, stop_hz: 1500, lines: 400 }
modal_damping: 0.02

substructures:
  - name: bed
    fe:
      material: cast_iron
      boxes: [{ origin: [-0.8, -0.6, -0.3], size: [1.6, 1.2, 0.3], divisions: [8, 6, 2] }]
      fixed: [{ min: [-0.8, -0.6, -0.3], max: [0.8, 0.6, -0.3] }]
    modes: { up_to_hz: 5000, residual: true }
  - name: left_column
    fe:
      material: cast_iron
      boxes: [{ origin: [-0.8, -0.6, 0.0], size: [0.2, 1.2, 0.6], divisions: [2, 6, 3] }]
    modes: { up_to_hz: 5000, residual: true }
  - name: right_column
    fe:
      material: cast_iron
      boxes: [{ origin: [0.6, -0.6, 0.0], size: [0.2, 1.2, 0.6], divisions: [2, 6, 3] }]
    modes: { up_to_hz: 5000, residual: true }
  - name: beam
    fe:
      material: cast_iron
      boxes: [{ origin: [-0.8, -0.1, 0.6], size: [1.6, 0.2, 0.2], divisions: [8, 2, 2] }]
    modes: { up_to_hz: 5000, residual: true }
  - name: carriage
    fe:
      material: cast_iron
      boxes: [{ origin: [-0.1, -0.2, 0.6], size: [0.2, 0.1, 0.2], divisions: [2, 1, 2] }]
    modes: { up_to_hz: 5000, residual: true }
  - name: ram
    fe:
      material: steel
      boxes: [{ origin: [-0.05, -0.3, 0.2], size: [0.1, 0.1, 0.6], divisions: [1, 1, 6] }]
    modes: { up_to_hz: 5000, residual: true }

axes:
  - name: x
    linear: { direction: [1, 0, 0], stroke: [-0.4, 0.4] }
  - name: y
    linear: { direction: [0, 1, 0], stroke: [-0.3, 0.3] }
  - name: z
    linear: { direction: [0, 0, 1], stroke: [0.0, 0.2] }

kinematics:
  - { substructure: bed }
  - { substructure: left_column, parent: bed }
  - { substructure: right_column, parent: bed }
  - { substructure: beam, parent: bed, axis: y }
  - { substructure: carriage, parent: beam, axis: x }
  - { substructure: ram, parent: carriage, axis: z }

points:
  - { name: tool, substructure: ram, near: { at: [0.05, -0.2, 0.2], tolerance: 0.001 } }
  - { name: workpiece, substructure: bed, near: { at: [0.0, 0.0, 0.0], tolerance: 0.001 } }

contacts:
  - name: left_bolts
    carriage: { substructure: left_column, region: { min: [-0.8, -0.6, 0.0], max: [-0.6, 0.6, 0.0] } }
    track: { substructure: bed, region: { min: [-0.8, -0.6, 0.0], max: [-0.6, 0.6, 0.0] } }
    window: { min: [-0.8, -0.6, 0.0], max: [-0.6, 0.6, 0.0] }
    dofs: 6
    joint: { directions: [{ stiffness: 2.0e9 }, { stiffness: 2.0e9 }, { stiffness: 5.0e9 }, { stiffness: 2.0e8 }, { stiffness: 2.0e8 }, { stiffness: 2.0e8 }] }
  - name: right_bolts
    carriage: { substructure: right_column, region: { min: [0.6, -0.6, 0.0], max: [0.8, 0.6, 0.0] } }
    track: { substructure: bed, region: { min: [0.6, -0.6, 0.0], max: [0.8, 0.6, 0.0] } }
    window: { min: [0.6, -0.6, 0.0], max: [0.8, 0.6, 0.0] }
    dofs: 6
    joint: { directions: [{ stiffness: 2.0e9 }, { stiffness: 2.0e9 }, { stiffness: 5.0e9 }, { stiffness: 2.0e8 }, { stiffness: 2.0e8 }, { stiffness: 2.0e8 }] }
  # The beam's two ends ride on the columns' tops: the loop's contacts.
  - name: left_rail
    carriage: { substructure: beam, region: { min: [-0.8, -0.1, 0.6], max: [-0.6, 0.1, 0.6] } }
    track: { substructure: left_column, region: { min: [-0.8, -0.6, 0.6], max: [-0.6, 0.6, 0.6] } }
    # Two rail node spacings long, so it always holds at least two rows (a non-collinear patch).
    window: { min: [-0.8, -0.2, 0.6], max: [-0.6, 0.2, 0.6] }
    dofs: 6
    joint:
      directions: [{ stiffness: 5.0e8, damping_ratio: 0.1 }, free, { stiffness: 1.0e9, damping_ratio: 0.1 }, { stiffness: 2.0e7, damping_ratio: 0.1 }, { stiffness: 2.0e7, damping_ratio: 0.1 }, { stiffness: 2.0e7, damping_ratio: 0.1 }]
  - name: right_rail
    carriage: { substructure: beam, region: { min: [0.6, -0.1, 0.6], max: [0.8, 0.1, 0.6] } }
    track: { substructure: right_column, region: { min: [0.6, -0.6, 0.6], max: [0.8, 0.6, 0.6] } }
    window: { min: [0.6, -0.2, 0.6], max: [0.8, 0.2, 0.6] }
    dofs: 6
    joint:
      directions: [{ stiffness: 5.0e8, damping_ratio: 0.1 }, free, { stiffness: 1.0e9, damping_ratio: 0.1 }, { stiffness: 2.0e7, damping_ratio: 0.1 }, { stiffness: 2.0e7, damping_ratio: 0.1 }, { stiffness: 2.0e7, damping_ratio: 0.1 }]
  - name: x_guides
    carriage: { substructure: carriage, region: { min: [-0.1, -0.1, 0.6], max: [0.1, -0.1, 0.8] } }
    track: { substructure: beam, region: { min: [-0.8, -0.1, 0.6], max: [0.8, -0.1, 0.8] } }
    window: { min: [-0.2, -0.1, 0.6], max: [0.2, -0.1, 0.8] }
    dofs: 6
    joint:
      directions: [free, { stiffness: 5.0e8, damping_ratio: 0.1 }, { stiffness: 5.0e8, damping_ratio: 0.1 }, { stiffness: 2.0e7, damping_ratio: 0.1 }, { stiffness: 2.0e7, damping_ratio: 0.1 }, { stiffness: 2.0e7, damping_ratio: 0.1 }]
  # Blocks on the carriage, rails on the ram: the window is the blocks' footprint and the ram's
  # rail nodes slide through it.
  - name: z_guides
    carriage: { substructure: carriage, region: { min: [-0.1, -0.2, 0.6], max: [0.1, -0.2, 0.8] } }
    track: { substructure: ram, region: { min: [-0.05, -0.2, 0.2], max: [0.05, -0.2, 0.8] } }
    window: { min: [-0.05, -0.2, 0.6], max: [0.05, -0.2, 0.8] }
    dofs: 6
    joint:
      directions: [{ stiffness: 3.0e8, damping_ratio: 0.1 }, { stiffness: 3.0e8, damping_ratio: 0.1 }, free, { stiffness: 1.0e7, damping_ratio: 0.1 }, { stiffness: 1.0e7, damping_ratio: 0.1 }, { stiffness: 1.0e7, damping_ratio: 0.1 }]

outputs:
  - { name: tool_point, point: tool, directions: [x, y, z] }
  - { name: tool_workpiece, point: tool, directions: [x, y, z], relative_to: workpiece }

positions:
  grid:
    x: { from: -0.4, to: 0.4, count: 2 }
    y: { from: -0.3, to: 0.3, count: 2 }
    z: { from: 0.0, to: 0.2, count: 2 }
