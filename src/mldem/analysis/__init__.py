"""Analyses reusable on any record: coordination, fabric, forces, stresses, motion,
packing fraction and angle of repose. Functions take plain arrays; ``*_at``
helpers take a Record and a frame index. Plotting lives in
``mldem.analysis.plotting`` (imports matplotlib)."""

from .coordination import (
    ContactSet,
    coordination_at,
    coordination_histogram,
    coordination_numbers,
    detect_contacts,
    mean_coordination,
)
from .fabric import (
    RoseHistogram,
    anisotropy,
    contact_normal_angles,
    fabric_tensor,
    major_axis_angle,
    orientation_angles,
    rose_histogram,
)
from .forces import ForceChains, contact_force_vectors, force_chains, force_histogram
from .frame import Frame, frame, world_outlines
from .motion import (
    contact_potential_energy,
    kinetic_energy,
    mass_and_inertia,
    mean_speed,
    mean_velocity,
    motion_history,
    relative_kinetic_energy,
)
from .packing import packing_fraction, packing_fraction_at, solid_area_in_region
from .repose import (
    ReposeFit,
    SurfaceProfile,
    angle_of_repose,
    angle_of_repose_at,
    fit_angle_of_repose,
    surface_profile,
)
from .stresses import (
    axial_lateral_stress,
    love_stress,
    love_stress_at,
    wall_orientation,
    wall_stress,
    wall_stress_history,
)

__all__ = [
    "ContactSet",
    "ForceChains",
    "Frame",
    "ReposeFit",
    "RoseHistogram",
    "SurfaceProfile",
    "angle_of_repose",
    "angle_of_repose_at",
    "anisotropy",
    "axial_lateral_stress",
    "contact_force_vectors",
    "contact_normal_angles",
    "contact_potential_energy",
    "coordination_at",
    "coordination_histogram",
    "coordination_numbers",
    "detect_contacts",
    "fabric_tensor",
    "fit_angle_of_repose",
    "force_chains",
    "force_histogram",
    "frame",
    "kinetic_energy",
    "love_stress",
    "love_stress_at",
    "major_axis_angle",
    "mass_and_inertia",
    "mean_coordination",
    "mean_speed",
    "mean_velocity",
    "motion_history",
    "orientation_angles",
    "packing_fraction",
    "packing_fraction_at",
    "relative_kinetic_energy",
    "rose_histogram",
    "solid_area_in_region",
    "surface_profile",
    "wall_orientation",
    "wall_stress",
    "wall_stress_history",
    "world_outlines",
]
