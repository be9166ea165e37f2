"""The emotion model: tables, propensity, stimulation, ECF, decay and stimuli."""

from .model import CONVENTIONS, PRESETS, UPDATES, EmotionModel, preset_parameters
from .stimuli import DEFAULT_STIMULI, StimulusTable
from .tables import EMOTION_PAD, EMOTIONS_3, EMOTIONS_6, MEHRABIAN, emotion_pad_table

__all__ = [
    "CONVENTIONS",
    "DEFAULT_STIMULI",
    "EMOTIONS_3",
    "EMOTIONS_6",
    "EMOTION_PAD",
    "MEHRABIAN",
    "PRESETS",
    "UPDATES",
    "EmotionModel",
    "StimulusTable",
    "emotion_pad_table",
    "preset_parameters",
]
