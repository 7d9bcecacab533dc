"""The InDex model's parts: backbones (context z_VLA + the hosted Stage-1 expert), the Stage-1 EEF–γ flow,
the Stage-2 hand decoders, and `IndexModel`, which wires them per variant. LeRobot-facing glue
(`IndexPolicy`, processors) lives in `lerobot_index.modeling_index` / `processor_index`.
"""
