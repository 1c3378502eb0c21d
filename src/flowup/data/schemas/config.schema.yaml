$schema: "https://json-schema.org/draft/2020-12/schema"
title: flowup configuration (config/cases.yaml)
description: >
  Cases of the DEM -> pore -> Stokes -> upscaling -> fit -> Biot workflow. Defaults given here
  are applied by flowup.config.resolve_cases; precedence (low to high): schema default <
  profile < `defaults` < the `base` case chain < the case's own entry. SI units throughout
  unless a key says otherwise (`*_kpa`). `conventions` (as-printed | hybge-flow3d) follows
  the same precedence and then fills the stage keys it governs (pore.cleanup, flow.wall,
  upscale.formula) wherever they are still null; a stage key given explicitly anywhere in
  the chain (defaults, a base case, the case) wins over `conventions`.
type: object
additionalProperties: false
required: [profile, profiles, cases]

$defs:
  name:
    type: string
    pattern: "^[A-Za-z][A-Za-z0-9_.-]{0,31}$"
    description: letters, digits, '_', '.', '-'; starts with a letter; at most 32 characters

  conventions:
    type: string
    enum: [as-printed, hybge-flow3d]
    description: >-
      which conventions turn a pore space into K (docs/upscale.md, "Conventions"):
      as-printed = the paper's eqs. 16-20 as printed (no clean-up, corner_zero walls,
      eq. 19); hybge-flow3d = what HybGe-Flow3D, the paper's solver, does (geometry
      clean-up, reflect walls, its upscaling formula). Sets the defaults of pore.cleanup,
      flow.wall and upscale.formula

  dem:
    type: object
    additionalProperties: false
    description: DEM packing and LIGGGHTS protocol (paper §2)
    properties:
      seed: {type: integer, minimum: 0, maximum: 2147483647, default: 1,
             description: seed of the numpy Generator that draws radii and centroids}
      box_length: {type: number, exclusiveMinimum: 0, description: "m, edge of the cube (from the profile)"}
      rmin: {type: number, exclusiveMinimum: 0, default: 1.5e-4, description: "m, minimum radius"}
      rmax: {type: number, exclusiveMinimum: 0, default: 3.0e-4, description: "m, maximum radius"}
      radius_scale: {type: number, exclusiveMinimum: 0, maximum: 10, default: 1.0,
                     description: "factor on rmin and rmax (case C: 2^(-1/3))"}
      initial_porosity: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1, default: 0.45,
                         description: "nominal porosity 1 - sum(V_p)/V_box of the generated overlapping packing (spheres added until reached); 0.45 relaxes to a loose, barely jammed state that the hydrostatic servo then compacts (docs/dem-calibration.md)"}
      density: {type: number, exclusiveMinimum: 0, default: 2650.0, description: "kg/m^3 (specific gravity 2.65)"}
      shear_modulus: {type: number, exclusiveMinimum: 0, default: 4.5e+8,
                      description: "Pa, particle shear modulus. Default 450 MPa (quartz 29 GPa / 64): softened particles that reproduce the paper's compaction d_eta(100->1000 kPa) = 0.015-0.0165 (docs/dem-calibration.md). The paper's stated quartz value 29 GPa compacts only ~0.002 (documented paper-material snippet in config/cases.yaml)"}
      poisson_ratio: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 0.5, default: 0.31}
      friction: {type: number, minimum: 0, maximum: 10, default: 0.5,
                 description: "particle-particle sliding friction coefficient"}
      wall_friction: {type: number, minimum: 0, maximum: 10, default: 0.0,
                      description: "particle-wall friction (0 = smooth walls; case D: frictional)"}
      restitution: {type: number, exclusiveMinimum: 0, maximum: 1, default: 0.5,
                    description: coefficient of restitution (sets the Hertz damping)}
      sigma0_kpa: {type: number, exclusiveMinimum: 0, default: 50.0, description: "kPa, hydrostatic preparation stress"}
      loads_kpa:
        type: array
        minItems: 1
        maxItems: 99
        items: {type: number, exclusiveMinimum: 0}
        description: "kPa, vertical stress of each snapshot; rising then falling (loading then unloading)"
      equilibration_multiplier: {type: number, minimum: 1, maximum: 100, default: 1,
                                 description: "more cycles to kinetic equilibrium (case B1): multiplies equilibration_steps, free_steps and the step caps, divides ufr_tolerance"}
      timestep_fraction: {type: number, exclusiveMinimum: 0, maximum: 0.5, default: 0.2,
                          description: "time step as a fraction of the Rayleigh time pi r_min sqrt(rho/G)/(0.1631 nu + 0.8766) of the smallest sphere"}
      stress_tolerance: {type: number, exclusiveMinimum: 0, maximum: 0.1, default: 0.005,
                         description: "relative tolerance on the measured wall stress (paper: 0.5 %)"}
      ranks: {type: integer, minimum: 1, maximum: 256, default: 1,
              description: "MPI ranks for LIGGGHTS (= the threads of the DEM rules)"}
      preparation_friction: {type: number, minimum: 0, maximum: 10, default: 0.05,
                             description: "particle-particle friction during relaxation and the hydrostatic servo (sets the looseness of the initial state); `friction` applies from level 01 on"}
      skin_fraction: {type: number, exclusiveMinimum: 0, maximum: 2, default: 0.25,
                      description: "neighbour skin as a fraction of the smallest radius"}
      servo_strain_rate: {type: number, exclusiveMinimum: 0, default: 20.0,
                          description: "1/s, maximum servo wall speed divided by the box edge (must stay below skin/(2 dt))"}
      servo_gain: {type: number, exclusiveMinimum: 0, maximum: 100, default: 5.0,
                   description: "proportional gain of the top-wall servo in the load levels: wall speed = gain x max speed x relative force error"}
      hydrostatic_servo_gain: {type: number, exclusiveMinimum: 0, maximum: 100, default: 2.0,
                               description: "proportional gain of the six servo walls of the hydrostatic preparation (higher gains make the six coupled walls oscillate)"}
      check_steps: {type: integer, minimum: 10, maximum: 100000, default: 500,
                    description: "time steps between two checks of the equilibrium criterion"}
      equilibration_steps: {type: integer, minimum: 0, default: 1000,
                            description: "time steps cycled with the walls held before the kinetic-equilibrium test (x equilibration_multiplier)"}
      ufr_tolerance: {type: number, exclusiveMinimum: 0, maximum: 1, default: 0.005,
                      description: "kinetic equilibrium: mean |F_i| / (sigma <pi r^2>) below this (divided by equilibration_multiplier)"}
      max_servo_steps: {type: integer, minimum: 1, default: 60000,
                        description: "most time steps of one servo phase (x equilibration_multiplier)"}
      max_hold_steps: {type: integer, minimum: 1, default: 40000,
                       description: "most time steps of one hold (equilibration) phase (x equilibration_multiplier)"}
      max_attempts: {type: integer, minimum: 1, maximum: 1000, default: 10,
                     description: "servo-hold-measure cycles per level before the level fails (worst case per level: max_attempts x (max_servo_steps + max_hold_steps) steps)"}
      quench_every: {type: integer, minimum: 1, maximum: 10000, default: 10,
                     description: "relaxation: time steps between two zeroings of the velocities"}
      quench_ufr: {type: number, exclusiveMinimum: 0, default: 0.05,
                   description: "relaxation ends when the unbalanced-force ratio (w.r.t. sigma0) is below this"}
      max_quench: {type: integer, minimum: 1, default: 1000, description: "most quench cycles of the relaxation"}
      free_steps: {type: integer, minimum: 0, default: 2000,
                   description: "time steps of free equilibration after the relaxation (walls at rest)"}

  pore:
    type: object
    additionalProperties: false
    description: voxelization and pre-processing (paper §3)
    properties:
      grid_n: {type: integer, minimum: 16, maximum: 1024, description: "voxels per side (from the profile)"}
      trim: {type: number, minimum: 0, maximum: 0.2, default: 0.02, description: "p1, fraction trimmed per face"}
      pad: {type: number, minimum: 0, maximum: 0.5, default: 0.05, description: "p2, fluid layers on the inlet side as a fraction of N"}
      dead_ends: {type: string, enum: [keep, remove], default: keep,
                  description: "fluid cells connected to the inlet but not the outlet: keep (carry no flow) or remove"}
      spacing:
        type: string
        enum: [per-axis, cubic]
        default: per-axis
        description: >-
          cell shape of the rule-I grid: per-axis = the paper's N cells on every edge,
          h_d = L_d / N (both walls on cell faces, the grid follows the moving wall, so the
          trimmed porosity and K vary smoothly with load; the flow solver and the
          upscaling take (h_x, h_y, h_z)); cubic = cubes of edge max(L_d) / N, the shorter
          edges get round(L_d / h) cells (placement: grid_anchor), which makes the trimmed
          porosity jump by ~0.005 at the quick resolution when round(L_z/h) changes.
          docs/pore.md
      grid_anchor:
        type: string
        enum: [centre, walls]
        default: centre
        description: >-
          (spacing: cubic only)
          placement of the rule-I grid on a box edge that is not a whole number of cells:
          centre = uniform grid centred on the box (the trimmed porosity jumps by ~0.005 at
          the quick resolution when round(L_z/h) changes); walls = both walls on cell
          faces, the misfit (< h/2) in a seam at mid-edge: smooth porosity, but the seam
          lowers K across it by up to 6-8 % at the quick resolution. docs/pore.md
      cleanup:
        type: ["null", string]
        enum: [null, none, hybge-flow3d]
        default: null
        description: >-
          geometry clean-up of each padded flow domain: none, or hybge-flow3d (HybGe-Flow3D's
          geo_sanity -- a fluid voxel with solid on both sides along any axis, or on a domain
          face with solid inward, becomes solid, repeated to a fixed point -- then
          remove_dead_pores; docs/pore.md). Closes every one-voxel channel: needs ~9 voxels
          per sphere diameter. null = from `conventions`

  flow:
    type: object
    additionalProperties: false
    description: MAC Stokes solves (paper §4)
    properties:
      axes:
        type: array
        minItems: 1
        maxItems: 3
        uniqueItems: true
        items: {type: string, enum: [x, y, z]}
        default: [x, y, z]
        description: "axes to solve; a subset is fitted on the mean of the solved diagonal entries (docs/fit.md)"
      viscosity: {type: number, exclusiveMinimum: 0, default: 1.0, description: "Pa s"}
      inflow_velocity: {type: number, exclusiveMinimum: 0, default: 1.0, description: "m/s, peak of the parabolic inflow"}
      tolerance: {type: number, exclusiveMinimum: 0, maximum: 1.0e-3, default: 1.0e-8,
                  description: relative true residual of the full system}
      mem_limit_mb: {type: integer, minimum: 100, default: 8000, description: "MB, fail early above this estimate"}
      boundary: {type: string, enum: [staircase, subvoxel, cutcell], default: staircase,
                 description: "no-slip on the rule-I voxel faces (staircase) or on the exact sphere surfaces of the DEM snapshot (subvoxel, flowup.flow.subvoxel; the snapshot becomes an input of the flow jobs); cutcell: the exact walls in Shortley-Weller rows plus pressure cells and open faces from the sphere volume/area fractions (flowup.flow.cutcell; upscale.formula eq19 only); docs/flow.md, Sub-voxel boundary"}
      wall:
        type: ["null", string]
        enum: [null, corner_zero, reflect, corner_half, zero]
        default: null
        description: >-
          tangential no-slip at staircase walls (flowup.flow.mac.WALL_TREATMENTS, docs/flow.md):
          corner_zero (flowup's default: reflection at plane walls, zero at corners) or
          reflect (a wall half a cell away for every missing tangential neighbour, corners
          included: HybGe-Flow3D's rule). null = from `conventions`
      keep_fields:
        description: >-
          snapshots whose full Stokes fields (pressure, face velocities: ~100 MB per solve
          at 200^3) are kept as results/<case>/flow/fields_<snap>_<axis>.h5, with their
          ParaView sidecars; "all" keeps every solve. Every solve always keeps its small
          summary flow/stokes_<snap>_<axis>.h5 (means, profiles, mid-plane slices) and K;
          the other full fields are temporary (deleted once upscaled). Chosen per case:
          not inherited through base or derived_from (only from `defaults`). Changing it
          reruns no solve, but a newly named snapshot is solved again (docs/artifacts.md)
        default: []
        oneOf:
          - type: array
            uniqueItems: true
            items: {type: string, pattern: "^[0-9][0-9](r[0-9])?$"}
          - {type: string, enum: [all]}

  upscale:
    type: object
    additionalProperties: false
    description: upscaling to conductivity (paper §5)
    properties:
      inset: {type: number, minimum: 0, maximum: 0.4, default: 0.09, description: "p3, further inset of the trimmed box (eq19) or of the padded domain (hybge-flow3d)"}
      formula:
        type: ["null", string]
        enum: [null, eq19, hybge-flow3d]
        default: null
        description: >-
          eq19 (the paper's eqs. 17-20 as printed: inset of the trimmed sample, volume mean
          of the velocity with 0 in the solid) or hybge-flow3d (HybGe-Flow3D's
          multiscale_flow.cpp: K = phi_domain * mean(u over fluid-fluid faces in the inset
          of the padded domain) / G; docs/upscale.md). null = from `conventions`

  fit:
    type: object
    additionalProperties: false
    description: Carman-Kozeny fits (paper §5.4.3)
    properties:
      eta0_load_kpa: {type: number, exclusiveMinimum: 0, default: 100.0,
                      description: "kPa, loading-branch snapshot whose porosity normalises eta"}

  richardson:
    type: object
    additionalProperties: false
    description: >-
      discretization error of K: the listed snapshots are voxelized, solved and upscaled
      once more on a finer grid (grid_n * ratio) and K is reported with its Richardson
      estimate (docs/upscale.md); [] = off. Chosen per case: not inherited through base
      or derived_from (only from `defaults`)
    properties:
      snapshots:
        type: array
        uniqueItems: true
        items: {type: string, pattern: "^[0-9][0-9](r[0-9])?$"}
        default: []
        description: "snapshot ids (as in results/<case>/dem/snap_<id>.h5, e.g. '01', '05r2')"
      ratio: {type: number, minimum: 1.25, maximum: 4, default: 2.0,
              description: "h_coarse / h_fine; the fine grid has round(grid_n * ratio) cells per side (unless richardson.grid_n is set)"}
      grid_n:
        type: ["null", integer]
        minimum: 16
        maximum: 1024
        default: null
        description: "cells per side of the fine grid, in place of round(pore.grid_n * ratio) (null = from ratio); at least 1.25 times pore.grid_n"
      order: {type: number, exclusiveMinimum: 0, maximum: 4, default: 1.0,
              description: "assumed order p of K in the voxel size (voxelized packings: ~1, docs/upscale.md)"}

  removal:
    type: object
    additionalProperties: false
    required: [loads_kpa, porosity_targets]
    description: nested sphere removal (case D.r, paper §2.2.6)
    properties:
      loads_kpa:
        type: array
        minItems: 1
        items: {type: number, exclusiveMinimum: 0}
        description: "kPa, loading-branch snapshots of the parent case"
      porosity_targets:
        type: array
        minItems: 1
        maxItems: 9
        items: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1}
        description: porosity of each nested set at the first load, increasing
      seed: {type: integer, minimum: 0, default: 11,
             description: seed of the random removal order}
      relative_to:
        type: [number, "null"]
        default: null
        description: >
          null: porosity_targets are absolute. A number (e.g. 0.3853, the paper's case D at
          100 kPa): the targets were stated for a parent of that porosity and are shifted
          by (parent porosity - relative_to), keeping the paper's increments on a parent
          whose porosity differs (quick profile: small box, larger wall effect)

  case:
    type: object
    additionalProperties: false
    properties:
      description: {type: string}
      base: {$ref: "#/$defs/name", description: "case this one starts from"}
      derived_from: {$ref: "#/$defs/name", description: "parent whose snapshots this case post-processes"}
      removal: {$ref: "#/$defs/removal"}
      dem: {$ref: "#/$defs/dem"}
      pore: {$ref: "#/$defs/pore"}
      flow: {$ref: "#/$defs/flow"}
      upscale: {$ref: "#/$defs/upscale"}
      fit: {$ref: "#/$defs/fit"}
      richardson: {$ref: "#/$defs/richardson"}
      conventions: {$ref: "#/$defs/conventions"}
      comparison: {$ref: "#/$defs/comparison"}

  comparison:
    type: object
    additionalProperties: false
    description: >-
      K of the listed snapshots under each convention of `conventions` on the grid
      `grid_n`, side by side with the factor between them (results/<case>/comparison/
      table.csv, shown in the summary; docs/upscale.md). The chain reuses the case's DEM
      snapshots; a K that the main or Richardson chain already computes with the same
      conventions and grid is reused. Chosen per case: not inherited through base or
      derived_from (only from `defaults`); [] = off
    properties:
      snapshots:
        type: array
        uniqueItems: true
        items: {type: string, pattern: "^[0-9][0-9](r[0-9])?$"}
        default: []
        description: "snapshot ids (as in results/<case>/dem/snap_<id>.h5)"
      grid_n:
        type: ["null", integer]
        minimum: 16
        maximum: 1024
        default: null
        description: "voxels per side of the comparison grid (null = the profile's comparison_grid_n, else the case's pore.grid_n)"
      conventions:
        type: array
        minItems: 2
        uniqueItems: true
        items: {type: string, enum: [as-printed, hybge-flow3d]}
        default: [as-printed, hybge-flow3d]
        description: "conventions compared; the factor is last / first"

properties:
  profile:
    type: string
    description: name of the entry of `profiles` that sizes every case
  profiles:
    type: object
    minProperties: 1
    propertyNames: {$ref: "#/$defs/name"}
    additionalProperties:
      type: object
      additionalProperties: false
      required: [box_length, grid_n]
      properties:
        box_length: {type: number, exclusiveMinimum: 0, description: "m, DEM cube edge"}
        grid_n: {type: integer, minimum: 16, maximum: 1024, description: voxels per side}
        spheres_hint: {type: integer, minimum: 1, description: informative only}
        conventions: {$ref: "#/$defs/conventions"}
        comparison_grid_n: {type: integer, minimum: 16, maximum: 1024,
                            description: "default comparison.grid_n of every case under this profile (the quick grid is too coarse for the clean-up)"}
        viewable:
          type: object
          additionalProperties: false
          description: >-
            this profile's defaults of the top-level `viewable` (which wins where it sets a
            stage); e.g. the paper profile switches flow sidecars off
          properties:
            dem: {type: boolean}
            pore: {type: boolean}
            flow: {type: boolean}
  defaults:
    type: object
    additionalProperties: false
    properties:
      dem: {$ref: "#/$defs/dem"}
      pore: {$ref: "#/$defs/pore"}
      flow: {$ref: "#/$defs/flow"}
      upscale: {$ref: "#/$defs/upscale"}
      fit: {$ref: "#/$defs/fit"}
      richardson: {$ref: "#/$defs/richardson"}
      comparison: {$ref: "#/$defs/comparison"}
      conventions: {$ref: "#/$defs/conventions"}
  cases:
    type: object
    minProperties: 1
    propertyNames: {$ref: "#/$defs/name"}
    additionalProperties: {$ref: "#/$defs/case"}
  run_cases:
    type: array
    minItems: 1
    uniqueItems: true
    items: {$ref: "#/$defs/name"}
    description: >-
      run only these cases (plus the DEM case each derived case takes its snapshots
      from); every case is still validated. Absent: all cases. On the command line:
      `snakemake --cores 2 --config 'run_cases=[A,C]'`
  disk_check:
    type: boolean
    default: true
    description: >-
      before a run starts, estimate the bytes its missing artifacts will take (from the
      grid size; flowup.disk) and stop with the estimate when results/ has less free
      space; `--config disk_check=False` skips the check (Snakemake reads only True and
      False as booleans on the command line)
  viewable:
    type: object
    additionalProperties: false
    description: >-
      ParaView sidecars written beside each artifact of a stage (NAME.xdmf, plus NAME.viz.h5
      for voxel and flow fields; docs/artifacts.md). Precedence: schema default < the
      profile's `viewable` < this key. Flow sidecars are written only for the fields kept
      by flow.keep_fields. Changing these reruns no job;
      `flowup viz FILE.h5 ...` makes sidecars for artifacts that exist already.
    properties:
      dem: {type: boolean, default: true, description: "DEM snapshots (points with radii; XDMF only, no copy)"}
      pore: {type: boolean, default: true, description: "rule-I grids and flow domains (uint8 cell data)"}
      flow: {type: boolean, default: true,
             description: "Stokes solves (float32 pressure, cell-centred velocity, speed: ~16 bytes per cell before gzip)"}
  biot:
    type: object
    additionalProperties: false
    description: Darcy-scale Biot studies (paper §6)
    properties:
      examples: {type: boolean, default: true, description: "run the paper's Examples 6.1-6.3"}
      per_case: {type: boolean, default: true, description: "run Example 6.1 with each case's fitted kappa(eta)"}
