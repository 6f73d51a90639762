"""Validation of the head fit against ground truth, peers and the thesis.

ground_truth, metrics and report use NumPy and the native core only (no bpy); peers runs
trimesh's nricp_amberg without bpy and imports bpy only for the Shrinkwrap peer; render
needs bpy. validate.py is the entry script run inside Blender (docs/validation.md).
"""
