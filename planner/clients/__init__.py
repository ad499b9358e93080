"""VLM clients: one async interface, OpenAI-compatible and Anthropic implementations.

The implementations (`planner.clients.openai_chat`, `planner.clients.anthropic_messages`) import
their SDKs; `create_client` imports the one a model spec needs.
"""

from planner.clients.base import Completion, SamplingParams, VlmClient
from planner.clients.spec import ClientSettings, ModelSpec, create_client

__all__ = [
    "ClientSettings",
    "Completion",
    "ModelSpec",
    "SamplingParams",
    "VlmClient",
    "create_client",
]
