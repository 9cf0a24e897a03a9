"""MJCF bodies (quadruped.xml, biped.xml), their names, and the trunk-state reader (body.py)."""
