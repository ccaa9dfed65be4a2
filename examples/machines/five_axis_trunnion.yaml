# yaml-language-server: $schema=../../schemas/machine.schema.json
#
# A five-axis machine: the column layout of three_axis_column.yaml (spindle head on a column in Z,
# the column bolted to a bed) with the workpiece on an A/C trunnion: a saddle (Y) on the bed, an
# X carriage on the saddle, a cradle tilting about X (A axis) in two trunnion bearings on the
# carriage, and a rotary table turning about the cradle's Z (C axis) on one bearing.
# Frames: X to the right, Y towards the column, Z up; metres, degrees, Hz.
name: five-axis trunnion machine
frequency: { start_hz: 5, stop_hz: 2000, lines: 400 }
modal_damping: 0.02

substructures:
  - name: bed
    fe:
      material: cast_iron
      boxes: [{ origin: [-0.6, -0.6, -0.3], size: [1.2, 1.4, 0.3], divisions: [6, 7, 2] }]
      fixed: [{ min: [-0.6, -0.6, -0.3], max: [0.6, 0.8, -0.3] }]
    modes: { up_to_hz: 6000, residual: true }
  - name: column
    fe:
      material: cast_iron
      boxes: [{ origin: [-0.2, 0.4, 0.0], size: [0.4, 0.4, 1.2], divisions: [4, 2, 12] }]
    modes: { up_to_hz: 6000, residual: true }
  - name: spindle_head
    fe:
      material: cast_iron
      boxes: [{ origin: [-0.15, 0.15, 0.0], size: [0.3, 0.25, 0.5], divisions: [3, 2, 5] }]
      beams:
        - { name: spindle, from: [0.0, 0.275, 0.5], to: [0.0, 0.275, 0.0], elements: 4, diameter: 0.1, material: steel }
        - { name: nose, from: [0.0, 0.275, 0.0], to: [0.0, 0.275, -0.18], elements: 3, diameter: 0.07, material: steel }
      links:
        - { beam: spindle, end: start, region: { min: [-0.15, 0.15, 0.5], max: [0.15, 0.4, 0.5] }, stiffness: 5.0e9, rotational_stiffness: 5.0e8 }
        - { beam: spindle, end: end, region: { min: [-0.15, 0.15, 0.0], max: [0.15, 0.4, 0.0] }, stiffness: 5.0e9, rotational_stiffness: 5.0e8 }
    modes: { up_to_hz: 6000, residual: true }
  - name: saddle
    fe:
      material: cast_iron
      boxes: [{ origin: [-0.3, -0.3, 0.0], size: [0.6, 0.6, 0.1], divisions: [6, 6, 1] }]
    modes: { up_to_hz: 6000, residual: true }
  - name: x_carriage
    fe:
      material: cast_iron
      # A base plate with two trunnion supports standing on it at x = ±0.3.
      boxes:
        - { origin: [-0.4, -0.2, 0.1], size: [0.8, 0.4, 0.08], divisions: [8, 4, 1] }
        - { origin: [-0.4, -0.1, 0.18], size: [0.1, 0.2, 0.2], divisions: [1, 2, 2] }
        - { origin: [0.3, -0.1, 0.18], size: [0.1, 0.2, 0.2], divisions: [1, 2, 2] }
    modes: { up_to_hz: 6000, residual: true }
  - name: cradle
    fe:
      material: cast_iron
      # The cradle between the supports; its end faces at x = ±0.3 carry the bearings.
      boxes: [{ origin: [-0.3, -0.1, 0.18], size: [0.6, 0.2, 0.2], divisions: [6, 2, 2] }]
    modes: { up_to_hz: 6000, residual: true }
  - name: rotary_table
    fe:
      material: cast_iron
      boxes: [{ origin: [-0.1, -0.1, 0.38], size: [0.2, 0.2, 0.05], divisions: [2, 2, 1] }]
    modes: { up_to_hz: 6000, residual: true }

axes:
  - name: x
    linear: { direction: [1, 0, 0], stroke: [-0.2, 0.2] }
  - name: y
    linear: { direction: [0, 1, 0], stroke: [-0.2, 0.2] }
  - name: z
    linear: { direction: [0, 0, 1], stroke: [0.1, 0.6] }
  - name: a
    rotary: { point: [0.0, 0.0, 0.28], direction: [1, 0, 0], range_deg: [-30, 30] }
  - name: c
    rotary: { point: [0.0, 0.0, 0.0], direction: [0, 0, 1], range_deg: [-180, 180] }

kinematics:
  - { substructure: bed }
  - { substructure: column, parent: bed }
  - { substructure: spindle_head, parent: column, axis: z }
  - { substructure: saddle, parent: bed, axis: y }
  - { substructure: x_carriage, parent: saddle, axis: x }
  - { substructure: cradle, parent: x_carriage, axis: a }
  - { substructure: rotary_table, parent: cradle, axis: c }

points:
  - { name: tool, substructure: spindle_head, near: { at: [0.0, 0.275, -0.18], tolerance: 0.001 } }
  - { name: workpiece, substructure: rotary_table, near: { at: [0.0, 0.0, 0.43], tolerance: 0.001 } }

contacts:
  - name: z_block_1
    carriage: { substructure: spindle_head, region: { min: [-0.15, 0.15, 0.0], max: [-0.05, 0.15, 0.1] } }
    track: { substructure: column, region: { min: [-0.1, 0.4, 0.0], max: [-0.1, 0.4, 1.2] } }
    window: { min: [-0.15, 0.4, 0.0], max: [-0.05, 0.4, 0.1] }
    joint: { directions: [{ stiffness: 187.0e6, damping_ratio: 0.1 }, { stiffness: 187.0e6, damping_ratio: 0.1 }, free] }
  - name: z_block_2
    carriage: { substructure: spindle_head, region: { min: [0.05, 0.15, 0.0], max: [0.15, 0.15, 0.1] } }
    track: { substructure: column, region: { min: [0.1, 0.4, 0.0], max: [0.1, 0.4, 1.2] } }
    window: { min: [0.05, 0.4, 0.0], max: [0.15, 0.4, 0.1] }
    joint: { directions: [{ stiffness: 187.0e6, damping_ratio: 0.1 }, { stiffness: 187.0e6, damping_ratio: 0.1 }, free] }
  - name: z_block_3
    carriage: { substructure: spindle_head, region: { min: [-0.15, 0.15, 0.4], max: [-0.05, 0.15, 0.5] } }
    track: { substructure: column, region: { min: [-0.1, 0.4, 0.0], max: [-0.1, 0.4, 1.2] } }
    window: { min: [-0.15, 0.4, 0.4], max: [-0.05, 0.4, 0.5] }
    joint: { directions: [{ stiffness: 187.0e6, damping_ratio: 0.1 }, { stiffness: 187.0e6, damping_ratio: 0.1 }, free] }
  - name: z_block_4
    carriage: { substructure: spindle_head, region: { min: [0.05, 0.15, 0.4], max: [0.15, 0.15, 0.5] } }
    track: { substructure: column, region: { min: [0.1, 0.4, 0.0], max: [0.1, 0.4, 1.2] } }
    window: { min: [0.05, 0.4, 0.4], max: [0.15, 0.4, 0.5] }
    joint: { directions: [{ stiffness: 187.0e6, damping_ratio: 0.1 }, { stiffness: 187.0e6, damping_ratio: 0.1 }, free] }
  - name: column_bolts
    carriage: { substructure: column, region: { min: [-0.2, 0.4, 0.0], max: [0.2, 0.8, 0.0] } }
    track: { substructure: bed, region: { min: [-0.2, 0.4, 0.0], max: [0.2, 0.8, 0.0] } }
    window: { min: [-0.2, 0.4, 0.0], max: [0.2, 0.8, 0.0] }
    dofs: 6
    joint:
      directions:
        - { stiffness: 2.0e9, damping_ratio: 0.05 }
        - { stiffness: 2.0e9, damping_ratio: 0.05 }
        - { stiffness: 5.0e9, damping_ratio: 0.05 }
        - { stiffness: 2.0e8, damping_ratio: 0.05 }
        - { stiffness: 2.0e8, damping_ratio: 0.05 }
        - { stiffness: 2.0e8, damping_ratio: 0.05 }
  - name: y_guides
    carriage: { substructure: saddle, region: { min: [-0.3, -0.3, 0.0], max: [0.3, 0.3, 0.0] } }
    track: { substructure: bed, region: { min: [-0.3, -0.6, 0.0], max: [0.3, 0.4, 0.0] } }
    window: { min: [-0.3, -0.3, 0.0], max: [0.3, 0.3, 0.0] }
    dofs: 6
    joint:
      directions:
        - { stiffness: 4.0e8, damping_ratio: 0.1 }
        - free
        - { stiffness: 8.0e8, damping_ratio: 0.1 }
        - { stiffness: 3.0e7, damping_ratio: 0.1 }
        - { stiffness: 3.0e7, damping_ratio: 0.1 }
        - { stiffness: 3.0e7, damping_ratio: 0.1 }
  - name: x_guides
    carriage: { substructure: x_carriage, region: { min: [-0.4, -0.2, 0.1], max: [0.4, 0.2, 0.1] } }
    track: { substructure: saddle, region: { min: [-0.3, -0.3, 0.1], max: [0.3, 0.3, 0.1] } }
    window: { min: [-0.3, -0.2, 0.1], max: [0.3, 0.2, 0.1] }
    dofs: 6
    joint:
      directions:
        - free
        - { stiffness: 4.0e8, damping_ratio: 0.1 }
        - { stiffness: 8.0e8, damping_ratio: 0.1 }
        - { stiffness: 3.0e7, damping_ratio: 0.1 }
        - { stiffness: 3.0e7, damping_ratio: 0.1 }
        - { stiffness: 3.0e7, damping_ratio: 0.1 }
  # Trunnion bearings: the cradle's end faces turn about X inside the supports' inner faces; the
  # window holds the whole support face at any tilt, so the bearing stays fully engaged.
  - name: a_bearing_left
    carriage: { substructure: cradle, region: { min: [-0.3, -0.1, 0.18], max: [-0.3, 0.1, 0.38] } }
    track: { substructure: x_carriage, region: { min: [-0.3, -0.1, 0.18], max: [-0.3, 0.1, 0.38] } }
    window: { min: [-0.3, -0.15, 0.13], max: [-0.3, 0.15, 0.43] }
    dofs: 6
    joint:
      directions:
        - { stiffness: 1.0e9, damping_ratio: 0.05 }
        - { stiffness: 1.0e9, damping_ratio: 0.05 }
        - { stiffness: 1.0e9, damping_ratio: 0.05 }
        - free
        - { stiffness: 5.0e7, damping_ratio: 0.05 }
        - { stiffness: 5.0e7, damping_ratio: 0.05 }
  - name: a_bearing_right
    carriage: { substructure: cradle, region: { min: [0.3, -0.1, 0.18], max: [0.3, 0.1, 0.38] } }
    track: { substructure: x_carriage, region: { min: [0.3, -0.1, 0.18], max: [0.3, 0.1, 0.38] } }
    window: { min: [0.3, -0.15, 0.13], max: [0.3, 0.15, 0.43] }
    dofs: 6
    joint:
      directions:
        - { stiffness: 1.0e9, damping_ratio: 0.05 }
        - { stiffness: 1.0e9, damping_ratio: 0.05 }
        - { stiffness: 1.0e9, damping_ratio: 0.05 }
        - free
        - { stiffness: 5.0e7, damping_ratio: 0.05 }
        - { stiffness: 5.0e7, damping_ratio: 0.05 }
  # The C-axis bearing: the rotary table's bottom on the cradle's top face around the C axis.
  - name: c_bearing
    carriage: { substructure: rotary_table, region: { min: [-0.1, -0.1, 0.38], max: [0.1, 0.1, 0.38] } }
    track: { substructure: cradle, region: { min: [-0.1, -0.1, 0.38], max: [0.1, 0.1, 0.38] } }
    window: { min: [-0.15, -0.15, 0.38], max: [0.15, 0.15, 0.38] }
    dofs: 6
    joint:
      directions:
        - { stiffness: 1.5e9, damping_ratio: 0.05 }
        - { stiffness: 1.5e9, damping_ratio: 0.05 }
        - { stiffness: 3.0e9, damping_ratio: 0.05 }
        - { stiffness: 8.0e7, damping_ratio: 0.05 }
        - { stiffness: 8.0e7, damping_ratio: 0.05 }
        - free

outputs:
  - { name: tool_point, point: tool, directions: [x, y, z] }
  - { name: tool_workpiece, point: tool, directions: [x, y, z], relative_to: workpiece }

positions:
  list:
    - { x: 0.0, y: 0.0, z: 0.35, a: 0.0, c: 0.0 }
    - { x: 0.1, y: -0.1, z: 0.2, a: 20.0, c: 45.0 }
    - { x: -0.2, y: 0.2, z: 0.6, a: -30.0, c: 90.0 }
