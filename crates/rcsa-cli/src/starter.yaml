# yaml-language-server: $schema=machine.schema.json
#
# A starter machine written by `rcsa init`: a column standing on a fixed base, a carriage with a
# tool arm sliding up the column on two guide blocks (axis z). Run it with
#   rcsa run machine.yaml
# and grow it from here (docs/guide.md walks through a 5-axis machine). Units: m, s, Hz, N.
name: starter column
frequency: { start_hz: 10, stop_hz: 1500, lines: 300 }
modal_damping: 0.02          # default modal damping ratio of every substructure mode
cutting_coefficient: 2.0e9   # K_s (N/m²) for the limiting depth of cut in the report

substructures:
  # A built-in FE model: hex8 boxes of cast iron; `fixed` clamps the nodes in a region.
  - name: column
    fe:
      material: cast_iron
      boxes:
        - { origin: [-0.15, 0.0, 0.0], size: [0.3, 0.2, 1.0], divisions: [3, 2, 10] }
      fixed:
        - { min: [-0.15, 0.0, 0.0], max: [0.15, 0.2, 0.0] }
    # Keep the modes up to 5 kHz (or `count: N`); `residual: true` adds the static flexibility
    # of the modes left out, which truncation would lose (`rcsa verify` shows the difference).
    modes: { up_to_hz: 5000, residual: true }
  - name: carriage
    fe:
      material: cast_iron
      boxes:
        - { origin: [-0.15, -0.2, 0.0], size: [0.3, 0.2, 0.2], divisions: [3, 2, 2] }
      # A steel tool arm: a beam tied to the carriage's front face by a patch link.
      beams:
        - { name: arm, from: [0.0, -0.2, 0.1], to: [0.0, -0.35, 0.1], elements: 3, diameter: 0.05, material: steel }
      links:
        - { beam: arm, end: start, region: { min: [-0.15, -0.2, 0.0], max: [0.15, -0.2, 0.2] }, stiffness: 5.0e9, rotational_stiffness: 5.0e8 }
    modes: { up_to_hz: 5000, residual: true }

axes:
  - name: z
    linear: { direction: [0, 0, 1], stroke: [0.1, 0.7] }

# Where each body sits: the column is the fixed base, the carriage moves with z.
kinematics:
  - { substructure: column }
  - { substructure: carriage, parent: column, axis: z }

points:
  - { name: tool, substructure: carriage, near: { at: [0.0, -0.35, 0.1], tolerance: 0.001 } }

contacts:
  # Guide blocks: a patch on the carriage's back face (y = 0) slides over a strip of the column's
  # front face; the window (carriage frame) picks the column nodes in contact at each pose. Six
  # DOFs per virtual point: stiff across the rail (x, y) and in the three rotations, free along
  # it (z: the drive is not modelled).
  - name: block_left
    carriage: { substructure: carriage, region: { min: [-0.15, 0.0, 0.0], max: [-0.05, 0.0, 0.2] } }
    track: { substructure: column, region: { min: [-0.15, 0.0, 0.0], max: [-0.05, 0.0, 1.0] } }
    window: { min: [-0.15, 0.0, 0.0], max: [-0.05, 0.0, 0.2] }
    dofs: 6
    joint:
      directions:
        - { stiffness: 2.0e8, damping_ratio: 0.1 }
        - { stiffness: 2.0e8, damping_ratio: 0.1 }
        - free
        - { stiffness: 1.0e6, damping_ratio: 0.1 }
        - { stiffness: 1.0e6, damping_ratio: 0.1 }
        - { stiffness: 1.0e6, damping_ratio: 0.1 }
  - name: block_right
    carriage: { substructure: carriage, region: { min: [0.05, 0.0, 0.0], max: [0.15, 0.0, 0.2] } }
    track: { substructure: column, region: { min: [0.05, 0.0, 0.0], max: [0.15, 0.0, 1.0] } }
    window: { min: [0.05, 0.0, 0.0], max: [0.15, 0.0, 0.2] }
    dofs: 6
    joint:
      directions:
        - { stiffness: 2.0e8, damping_ratio: 0.1 }
        - { stiffness: 2.0e8, damping_ratio: 0.1 }
        - free
        - { stiffness: 1.0e6, damping_ratio: 0.1 }
        - { stiffness: 1.0e6, damping_ratio: 0.1 }
        - { stiffness: 1.0e6, damping_ratio: 0.1 }

outputs:
  - { name: tool_point, point: tool, directions: [x, y] }

positions:
  grid:
    z: { from: 0.1, to: 0.7, count: 5 }
