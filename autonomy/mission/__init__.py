"""Mission profiles (YAML schema) and the mission state machine."""

from autonomy.mission.machine import MissionEvent, MissionPhase, MissionStateMachine, MissionStep
from autonomy.mission.profile import Behaviour, MissionProfile, Place, SearchPattern, load_profile

__all__ = [
    "Behaviour",
    "MissionEvent",
    "MissionPhase",
    "MissionProfile",
    "MissionStateMachine",
    "MissionStep",
    "Place",
    "SearchPattern",
    "load_profile",
]
