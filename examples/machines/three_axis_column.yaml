# yaml-language-server: $schema=../../schemas/machine.schema.json
#
# The paper's layout (Law & Ihlenfeldt 2015, Fig. 2) on toy FE substructures: a spindle head
# with four guide blocks on a column (Z), the column bolted to a bed, a table on a saddle (X)
# on the bed (Y). Frames: X to the right, Y towards the column, Z up; metres, seconds, Hz.
name: three-axis column machine
frequency: { start_hz: 5, stop_hz: 2000, lines: 1000 }
modal_damping: 0.02

substructures:
  - name: bed
    fe:
      material: cast_iron
      boxes:
        - { origin: [-0.6, -0.6, -0.3], size: [1.2, 1.4, 0.3], divisions: [6, 7, 2] }
      fixed:
        - { min: [-0.6, -0.6, -0.3], max: [0.6, 0.8, -0.3] }
    modes: { up_to_hz: 6000, residual: true }
  - name: column
    fe:
      material: cast_iron
      boxes:
        - { origin: [-0.2, 0.4, 0.0], size: [0.4, 0.4, 1.2], divisions: [4, 2, 12] }
    modes: { up_to_hz: 6000, residual: true }
  - name: spindle_head
    fe:
      material: cast_iron
      boxes:
        - { origin: [-0.15, 0.15, 0.0], size: [0.3, 0.25, 0.5], divisions: [3, 2, 5] }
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
      boxes:
        - { origin: [-0.3, -0.3, 0.0], size: [0.6, 0.6, 0.1], divisions: [6, 6, 1] }
    modes: { up_to_hz: 6000, residual: true }
  - name: table
    fe:
      material: cast_iron
      boxes:
        - { origin: [-0.35, -0.25, 0.1], size: [0.7, 0.5, 0.08], divisions: [7, 5, 1] }
    modes: { up_to_hz: 6000, residual: true }

axes:
  - name: x
    linear: { direction: [1, 0, 0], stroke: [-0.2, 0.2] }
  - name: y
    linear: { direction: [0, 1, 0], stroke: [-0.2, 0.2] }
  - name: z
    linear: { direction: [0, 0, 1], stroke: [0.1, 0.6] }

kinematics:
  - { substructure: bed }
  - { substructure: column, parent: bed }
  - { substructure: spindle_head, parent: column, axis: z, offset: [0.0, 0.0, 0.0] }
  - { substructure: saddle, parent: bed, axis: y }
  - { substructure: table, parent: saddle, axis: x }

points:
  - { name: tool, substructure: spindle_head, near: { at: [0.0, 0.275, -0.18], tolerance: 0.001 } }
  - { name: workpiece, substructure: table, near: { at: [0.05, 0.05, 0.18], tolerance: 0.001 } }

contacts:
  # Four guide blocks on the spindle head's back face (y = 0.15) on two column rails (y = 0.4).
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
  # The column bolted to the bed: a fixed window, stiff in all directions.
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
  # Saddle on the bed (Y guides) and table on the saddle (X guides), one contact each.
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
    carriage: { substructure: table, region: { min: [-0.35, -0.25, 0.1], max: [0.35, 0.25, 0.1] } }
    track: { substructure: saddle, region: { min: [-0.3, -0.3, 0.1], max: [0.3, 0.3, 0.1] } }
    window: { min: [-0.3, -0.25, 0.1], max: [0.3, 0.25, 0.1] }
    dofs: 6
    joint:
      directions:
        - free
        - { stiffness: 4.0e8, damping_ratio: 0.1 }
        - { stiffness: 8.0e8, damping_ratio: 0.1 }
        - { stiffness: 3.0e7, damping_ratio: 0.1 }
        - { stiffness: 3.0e7, damping_ratio: 0.1 }
        - { stiffness: 3.0e7, damping_ratio: 0.1 }

outputs:
  - { name: tool_point, point: tool, directions: [x, y, z] }
  - { name: tool_workpiece, point: tool, directions: [x, y, z], relative_to: workpiece }

positions:
  grid:
    x: { from: -0.2, to: 0.2, count: 3 }
    y: { from: -0.2, to: 0.2, count: 3 }
    z: { from: 0.1, to: 0.6, count: 3 }
