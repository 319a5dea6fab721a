"""Drake LeafSystems of the tool and the paper."""

from drawing_drake.systems.deposition import Deposition
from drawing_drake.systems.tool_wear import ToolWear

__all__ = ["Deposition", "ToolWear"]
