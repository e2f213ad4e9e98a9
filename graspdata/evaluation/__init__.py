"""Closed-loop evaluation: any method's generated grasps through the simulate protocol.

``graspdata.evaluate(predictions, objects, out)`` (or ``graspdata evaluate``) runs each
grasp through the simulate stage's trial (pre-grasp derived from the grasp, close,
gravity, shake, penetration against the mesh) and reports seed 000's Table IV/V columns
per method: penetration depth (cm) and volume (cm³) of the settled grasps, the generated
poses' own depth (cm) and success rate (%).

The stage is ``graspdata.evaluation.stage``; ``graspdata.evaluate`` runs it through the
runner (``graspdata.runs.evaluate``).
"""
