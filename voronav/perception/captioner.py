"""Farsight captioners: one sentence about what a look-around view shows (paper 3.3, Fig. 4).

The paper captions each farsight image with BLIP. The farsight view matters because it
reaches beyond the depth camera's mapping range, so a caption names what is visible there
too. :class:`SemanticCaptioner` writes such a sentence from the simulator's semantic frame
(the default in the built-in simulator, no model needed); :class:`BlipCaptioner` runs BLIP
on the RGB frame through ``transformers`` (optional extra ``voronav[llm]``).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol, Sequence

import numpy as np
from scipy import ndimage

from voronav.sim.env import frames_at
from voronav.sim.renderer import PixelGrid


class Captioner(Protocol):
    def caption(self, observation: dict) -> str:
        """One sentence describing the observation's view ("" when nothing can be named)."""


# ProcTHOR type names whose split into words reads badly.
_WORD_OVERRIDES = {
    "ArmChair": "armchair",
    "BasketBall": "basketball",
    "CounterTop": "countertop",
    "KeyChain": "keychain",
    "TableTopDecor": "tabletop decoration",
    "RoomDecor": "room decoration",
    "Desktop": "desktop computer",
}
_IRREGULAR_PLURALS = {"knife": "knives", "shelf": "shelves", "potato": "potatoes", "tomato": "tomatoes"}
_COUNT_WORDS = {2: "two", 3: "three", 4: "four", 5: "five"}


def natural_name(label_name: str) -> str:
    """Everyday words for a class name: ``"HousePlant"`` -> ``"house plant"``, ``"TVStand"``
    -> ``"tv stand"``, ``"CounterTop"`` -> ``"countertop"``; lowercase names pass through."""
    if label_name in _WORD_OVERRIDES:
        return _WORD_OVERRIDES[label_name]
    # Acronym runs ("TV" in "TVStand") stay one word; digits are words of their own.
    words = re.findall(r"[A-Z]+(?=[A-Z][a-z])|[A-Z]?[a-z]+|[A-Z]+|\d+", label_name)
    return " ".join(words).lower() if words else label_name.lower()


def plural(noun: str) -> str:
    """English plural of the last word of ``noun`` ("garbage can" -> "garbage cans")."""
    head, _, last = noun.rpartition(" ")
    if last in _IRREGULAR_PLURALS:
        last = _IRREGULAR_PLURALS[last]
    elif last.endswith(("s", "x", "ch", "sh")):
        last += "es"
    elif last.endswith("y") and last[-2:-1] not in "aeiou":
        last = last[:-1] + "ies"
    else:
        last += "s"
    return f"{head} {last}" if head else last


def _article(word: str) -> str:
    return f"an {word}" if word[0] in "aeiou" else f"a {word}"


def _counted(word: str, count: int) -> str:
    """"a bed", "two chairs", "several books"."""
    if count == 1:
        return _article(word)
    return f"{_COUNT_WORDS.get(count, 'several')} {plural(word)}"


def _join(items: list[str]) -> str:
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " and " + items[-1]


@dataclass(frozen=True)
class SemanticCaptionConfig:
    """What the semantic captioner names and how.

    ``min_pixel_fraction``: an object instance covering less of the frame is a speck and is
    left out. ``near_m``: objects whose median depth is nearer read "nearby", farther ones
    within the depth range "further ahead"; objects mostly without a depth reading (beyond
    the depth camera's range) read "in the distance". ``stride``: every k-th pixel of each
    row and column is read (the caption does not need full resolution). ``ignore``: class
    names never named (structure). ``doorway``: class names read as "a doorway".
    ``room_cues``: (class name, room) pairs; the largest visible cue names the view's room
    type, as an image captioner would ("a bedroom view with a bed ...").
    """

    min_pixel_fraction: float = 0.001
    near_m: float = 2.5
    max_objects: int = 8
    stride: int = 2
    ignore: tuple[str, ...] = ("void", "floor", "wall", "ceiling", "window", "Window", "Blinds", "LightSwitch")
    doorway: tuple[str, ...] = ("door", "Doorway", "Doorframe")
    room_cues: tuple[tuple[str, str], ...] = (
        ("Bed", "bedroom"),
        ("Toilet", "bathroom"),
        ("ShowerCurtain", "bathroom"),
        ("ShowerHead", "bathroom"),
        ("Fridge", "kitchen"),
        ("Microwave", "kitchen"),
        ("Toaster", "kitchen"),
        ("CoffeeMachine", "kitchen"),
        ("Sofa", "living room"),
    )

    def __post_init__(self) -> None:
        if not 0 <= self.min_pixel_fraction < 1:
            raise ValueError(
                f"SemanticCaptionConfig.min_pixel_fraction must be in [0, 1), got {self.min_pixel_fraction!r}")
        if not self.near_m > 0:
            raise ValueError(f"SemanticCaptionConfig.near_m must be > 0, got {self.near_m!r}")
        for name in ("max_objects", "stride"):
            if getattr(self, name) < 1:
                raise ValueError(f"SemanticCaptionConfig.{name} must be >= 1, got {getattr(self, name)!r}")


_NEARBY, _AHEAD, _DISTANCE = range(3)
_DISTANCE_WORDS = ("nearby", "further ahead", "in the distance")


@dataclass(frozen=True)
class CaptionGroup:
    """Visible instances of one class in one distance band (0 nearby, 1 further ahead, 2 in
    the distance): how many, how many pixels they cover, the room type they hint at."""

    word: str
    band: int
    count: int
    pixels: int
    room: str | None


class SemanticCaptioner:
    """Caption from the semantic frame: the visible object classes, largest first, with how
    far they are, e.g. ``"a bedroom view with a bed and a dresser nearby, a lamp in the
    distance"``. Reads only the observation (``semantic`` (H, W) label ids, ``depth``
    (H, W[, 1]) metres with 0 = no reading, optional ``instance`` (H, W) ids to count
    objects); deterministic. Returns "" when nothing is visible beyond structure.

    An object wholly nearer than the depth camera's minimum range also has no reading and
    reads "in the distance"; from an RVG node, which lies away from obstacles, that is rare.
    """

    def __init__(self, label_names: Sequence[str], config: SemanticCaptionConfig | None = None):
        self.config = cfg = config or SemanticCaptionConfig()
        cues = dict(cfg.room_cues)
        # Per label id: the words naming it ("" = never named) and the room type it hints at.
        self._words = [
            "" if n in cfg.ignore else "doorway" if n in cfg.doorway else natural_name(n) for n in label_names
        ]
        self._named = np.array([bool(w) for w in self._words])
        self._rooms = [cues.get(n) for n in label_names]

    def caption(self, observation: dict) -> str:
        groups = self.groups(observation)
        if not groups:
            return ""
        rooms = [g.room for g in groups if g.room]
        opening = f"{_article(rooms[0])} view" if rooms else "a view"
        phrases = []
        for band in (_NEARBY, _AHEAD, _DISTANCE):
            items = [_counted(g.word, g.count) for g in groups if g.band == band]
            if items:
                phrases.append(f"{_join(items)} {_DISTANCE_WORDS[band]}")
        return f"{opening} with {', '.join(phrases)}"

    def groups(self, observation: dict) -> list[CaptionGroup]:
        """The named groups (class, distance band), largest first, at most ``max_objects``."""
        cfg = self.config
        s = cfg.stride
        observation = frames_at(observation, PixelGrid(s))
        semantic = _field(observation, "semantic", 2)[::s, ::s]
        depth = _field(observation, "depth", None)
        depth = (depth[..., 0] if depth.ndim == 3 else depth)[::s, ::s]
        if depth.shape != semantic.shape:
            raise ValueError(f"observation 'depth' shape {depth.shape} differs from 'semantic' shape {semantic.shape}")
        if semantic.size and (semantic.min() < 0 or semantic.max() >= len(self._words)):
            raise ValueError(f"observation 'semantic' has label ids outside [0, {len(self._words)})")
        instance = observation.get("instance")
        # Without an instance frame each visible class counts as one object.
        instance = np.zeros_like(semantic) if instance is None else np.asarray(instance)[::s, ::s]

        named = self._named[semantic]
        span = int(instance.max(initial=0)) + 1
        keys, inverse, pixels = np.unique(
            semantic[named].astype(np.int64) * span + instance[named], return_inverse=True, return_counts=True
        )
        keep = pixels >= cfg.min_pixel_fraction * semantic.size
        if not keep.any():
            return []
        # No reading counts as farther than anything measured, so a mostly unmeasured object lands in the distance band.
        far = np.where(depth[named] > 0, depth[named], np.inf)
        median = np.asarray(ndimage.median(far, labels=inverse, index=np.flatnonzero(keep)))
        band = np.where(np.isinf(median), _DISTANCE, np.where(median < cfg.near_m, _NEARBY, _AHEAD))
        label_of = keys[keep] // span

        totals: dict[tuple[int, int], list[int]] = {}
        for lab, b, n in zip(label_of.tolist(), band.tolist(), pixels[keep].tolist()):
            count_pixels = totals.setdefault((lab, b), [0, 0])
            count_pixels[0] += 1
            count_pixels[1] += n
        groups = [
            CaptionGroup(self._words[lab], b, count, n, self._rooms[lab]) for (lab, b), (count, n) in totals.items()
        ]
        groups.sort(key=lambda g: (-g.pixels, g.word, g.band))
        return groups[: cfg.max_objects]


def _field(observation: dict, key: str, ndim: int | None) -> np.ndarray:
    if key not in observation:
        raise KeyError(f"observation has no {key!r} frame; got keys {sorted(observation)}")
    value = np.asarray(observation[key])
    if ndim is not None and value.ndim != ndim:
        raise ValueError(f"observation {key!r} must have {ndim} dimensions, got shape {value.shape}")
    return value


class BlipCaptioner:
    """BLIP image captioning (the paper's farsight captioner) on the observation's ``rgb``
    (H, W, 3) uint8 frame. Weights come from a local folder or the Hugging Face cache only.

    Parameters
    ----------
    model_path_or_id : a folder with a saved ``BlipForConditionalGeneration`` and its
        processor, or a hub id already in the local cache (e.g.
        ``"Salesforce/blip-image-captioning-base"``).
    device : torch device for the model.
    prompt : optional text the caption continues (BLIP's conditional captioning).
    max_new_tokens : caption length limit, tokens.
    """

    def __init__(
        self, model_path_or_id: str | Path, device: str = "cpu", prompt: str | None = None, max_new_tokens: int = 30
    ):
        from transformers import BlipForConditionalGeneration, BlipProcessor

        self.processor, self.model = load_local_pretrained(
            BlipProcessor, BlipForConditionalGeneration, model_path_or_id, device,
            "Salesforce/blip-image-captioning-base",
        )
        self.device = device
        self.prompt = prompt
        self.max_new_tokens = max_new_tokens

    def caption(self, observation: dict) -> str:
        import torch

        rgb = _field(frames_at(observation), "rgb", 3)
        if rgb.shape[2] != 3 or rgb.dtype != np.uint8:
            raise ValueError(f"observation 'rgb' must be (H, W, 3) uint8, got {rgb.shape} {rgb.dtype}")
        inputs = self.processor(images=rgb, text=self.prompt, return_tensors="pt").to(self.device)
        with torch.no_grad():
            tokens = self.model.generate(**inputs, max_new_tokens=self.max_new_tokens)
        return self.processor.decode(tokens[0], skip_special_tokens=True).strip()


def load_local_pretrained(processor_cls, model_cls, source: str | Path, device: str, example_id: str):
    """(processor, model in eval mode on ``device``) from a local folder or the Hugging Face
    cache, never the network; a clear error naming ``example_id`` when the weights are absent."""
    from huggingface_hub.errors import HFValidationError

    source = str(source)
    try:
        processor = processor_cls.from_pretrained(source, local_files_only=True)
        model = model_cls.from_pretrained(source, local_files_only=True).to(device).eval()
    except (OSError, HFValidationError) as err:  # HFValidationError: a missing folder read as a hub id
        raise FileNotFoundError(
            f"{model_cls.__name__} weights not found at {source!r} (looked locally and in the Hugging Face cache "
            f"only). On a machine with internet run `huggingface-cli download {example_id}` (and copy "
            "~/.cache/huggingface over), or save model and processor with save_pretrained() to a folder and pass it."
        ) from err
    return processor, model
