"""Controllers for the embodied bodies: the CPG of Eq. (1)/(3)-(4) driven by the measured trunk."""
from gaitshift.controllers.cpg import FEEDBACK_MODES, ControllerParams, CPGController

__all__ = ["FEEDBACK_MODES", "ControllerParams", "CPGController"]
