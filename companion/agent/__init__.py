"""The companion agent: swarm bus, the per-vehicle control loop, and `companion run` (`companion fly` is in companion.launch)."""

from companion.agent.agent import Agent, AgentConfig, AgentResult, Phase
from companion.agent.swarm import LocalSwarm, Neighbour, SwarmBus, SwarmState

__all__ = [
    "Agent",
    "AgentConfig",
    "AgentResult",
    "LocalSwarm",
    "Neighbour",
    "Phase",
    "SwarmBus",
    "SwarmState",
]
