"""Grounded-SAM detector: Grounding DINO boxes from a text prompt of the map categories,
SAM masks inside the boxes, painted into the map's label image (paper 3.2).

Runs through ``transformers`` (optional extra ``voronav[llm]``); torch and transformers are
imported when a detector is built. Weights are read from local folders only. The box and
mask post-processing are plain numpy functions, so they are tested without the models.
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np

from voronav.perception.captioner import load_local_pretrained
from voronav.sim.env import frames_at


def prompt_tokens(tokenizer, phrases: Sequence[str]) -> tuple[list[int], np.ndarray]:
    """Grounding DINO's text prompt ``"[CLS] bed . chair . [SEP]"`` built phrase by phrase.

    Returns the token ids and, per token, the index of the phrase it belongs to (-1 for
    the special tokens and the separating periods). BERT's word-piece tokenizer splits at
    spaces and punctuation, so these ids equal those of tokenizing the joined prompt.
    """
    ids, owner = [tokenizer.cls_token_id], [-1]
    period = tokenizer(".", add_special_tokens=False)["input_ids"]
    for k, phrase in enumerate(phrases):
        tokens = tokenizer(phrase.strip().lower(), add_special_tokens=False)["input_ids"]
        if not tokens:
            raise ValueError(f"prompt phrase {phrase!r} has no tokens")
        ids += tokens + period
        owner += [k] * len(tokens) + [-1] * len(period)
    ids.append(tokenizer.sep_token_id)
    owner.append(-1)
    return ids, np.array(owner, dtype=np.int64)


def boxes_from_logits(
    logits: np.ndarray,
    boxes_cxcywh: np.ndarray,
    token_category: np.ndarray,
    n_categories: int,
    box_threshold: float,
    text_threshold: float,
    image_hw: tuple[int, int],
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Detections of one image from Grounding DINO's raw outputs.

    Parameters
    ----------
    logits : (Q, T') query-token logits; the first T columns belong to the prompt tokens.
    boxes_cxcywh : (Q, 4) boxes (centre x, centre y, width, height) as fractions of the image.
    token_category : (T,) category index of each prompt token, -1 for special tokens.
    box_threshold : a query is kept when its highest probability over the prompt tokens
        exceeds this (Grounding DINO's box score) ...
    text_threshold : ... and the category it is given, the one owning its most probable
        category token, has a token probability above this.
    image_hw : (height, width) of the image, pixels.

    Returns
    -------
    boxes (N, 4) float (x0, y0, x1, y1) pixels, clipped to the image; categories (N,) int;
    scores (N,) float, the category's token probability.
    """
    t = len(token_category)
    if n_categories < 1:
        raise ValueError(f"n_categories must be >= 1, got {n_categories}")
    if logits.ndim != 2 or logits.shape[1] < t or boxes_cxcywh.shape != (logits.shape[0], 4):
        raise ValueError(f"expected logits (Q, >= {t}) and boxes (Q, 4), got {logits.shape} and {boxes_cxcywh.shape}")
    probs = 1.0 / (1.0 + np.exp(-logits[:, :t].astype(np.float64)))
    per_category = np.zeros((len(logits), n_categories))
    for k in range(n_categories):
        cols = token_category == k
        if cols.any():
            per_category[:, k] = probs[:, cols].max(axis=1)
    best = per_category.argmax(axis=1)
    score = per_category[np.arange(len(logits)), best]
    keep = (probs.max(axis=1) > box_threshold) & (score > text_threshold)
    h, w = image_hw
    cx, cy, bw, bh = boxes_cxcywh[keep].T
    boxes = np.stack([(cx - bw / 2) * w, (cy - bh / 2) * h, (cx + bw / 2) * w, (cy + bh / 2) * h], axis=1)
    boxes = np.clip(boxes, 0, [w, h, w, h])
    return boxes.reshape(-1, 4), best[keep], score[keep]


def paint_labels(
    masks: np.ndarray, categories: np.ndarray, scores: np.ndarray, boxes: np.ndarray | None = None
) -> np.ndarray:
    """The label image from instance masks: (N, H, W) bool masks, (N,) category indices,
    (N,) scores -> (H, W) int32 category per pixel, -1 where no mask is. Where masks
    overlap the higher score wins. With ``boxes`` (N, 4) (x0, y0, x1, y1) pixels, each mask
    is cut to its box (SAM is prompted with the box, spill outside it is an error)."""
    n, h, w = masks.shape
    labels = np.full((h, w), -1, dtype=np.int32)
    rows, cols = np.arange(h)[:, None] + 0.5, np.arange(w)[None, :] + 0.5
    for i in np.argsort(scores, kind="stable"):
        mask = masks[i]
        if boxes is not None:
            x0, y0, x1, y1 = boxes[i]
            mask = mask & (cols >= x0) & (cols <= x1) & (rows >= y0) & (rows <= y1)
        labels[mask] = categories[i]
    return labels


class GroundedSAMDetector:
    """Open-vocabulary detector (a :class:`Detector`): Grounding DINO + SAM on ``rgb``.

    Parameters
    ----------
    dino_path : folder with a saved ``GroundingDinoForObjectDetection`` and its processor
        (or a hub id in the local Hugging Face cache, e.g. ``IDEA-Research/grounding-dino-tiny``).
    sam_path : the same for ``SamModel`` + ``SamProcessor`` (e.g. ``facebook/sam-vit-base``).
    categories : map category names (``MapConfig.categories``); the label image holds their indices.
    box_threshold, text_threshold : Grounding DINO's thresholds (Grounded-SAM defaults).
    device : torch device of both models.
    phrases : the text prompt's phrase per category (default: the category names).
    """

    def __init__(
        self,
        dino_path: str | Path,
        sam_path: str | Path,
        categories: Sequence[str],
        box_threshold: float = 0.35,
        text_threshold: float = 0.25,
        device: str = "cpu",
        phrases: Sequence[str] | None = None,
    ):
        from transformers import AutoProcessor, GroundingDinoForObjectDetection, SamModel, SamProcessor

        phrases = list(categories if phrases is None else phrases)
        if len(phrases) != len(categories) or not phrases:
            raise ValueError(
                f"need one prompt phrase per category: {len(categories)} categories, {len(phrases)} phrases")
        self.categories = list(categories)
        self.box_threshold, self.text_threshold, self.device = box_threshold, text_threshold, device
        self.dino_processor, self.dino = load_local_pretrained(
            AutoProcessor, GroundingDinoForObjectDetection, dino_path, device, "IDEA-Research/grounding-dino-tiny")
        self.sam_processor, self.sam = load_local_pretrained(
            SamProcessor, SamModel, sam_path, device, "facebook/sam-vit-base")
        ids, self._token_category = prompt_tokens(self.dino_processor.tokenizer, phrases)
        max_len = self.dino.config.max_text_len
        if len(ids) > max_len:
            raise ValueError(
                f"the prompt of {len(phrases)} phrases is {len(ids)} tokens; Grounding DINO takes at most {max_len}")
        self._input_ids = ids

    def labels(self, observation: dict) -> np.ndarray:
        """(H, W) int32 map-category index per pixel, -1 where no category is seen."""
        import torch

        rgb = np.asarray(frames_at(observation)["rgb"]) if "rgb" in observation else None
        if rgb is None or rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
            raise ValueError("GroundedSAMDetector needs the observation's 'rgb' frame as (H, W, 3) uint8")
        h, w = rgb.shape[:2]
        with torch.no_grad():
            image = self.dino_processor.image_processor(images=rgb, return_tensors="pt").to(self.device)
            ids = torch.tensor([self._input_ids], device=self.device)
            out = self.dino(pixel_values=image["pixel_values"], pixel_mask=image.get("pixel_mask"), input_ids=ids,
                            attention_mask=torch.ones_like(ids), token_type_ids=torch.zeros_like(ids))
            boxes, categories, scores = boxes_from_logits(
                out.logits[0].float().cpu().numpy(), out.pred_boxes[0].float().cpu().numpy(), self._token_category,
                len(self.categories), self.box_threshold, self.text_threshold, (h, w))
            if not len(boxes):
                return np.full((h, w), -1, dtype=np.int32)
            prompt = self.sam_processor(images=rgb, input_boxes=[boxes.tolist()], return_tensors="pt").to(self.device)
            sam_out = self.sam(pixel_values=prompt["pixel_values"], input_boxes=prompt["input_boxes"],
                               multimask_output=False)
            masks = self.sam_processor.image_processor.post_process_masks(
                sam_out.pred_masks.cpu(), prompt["original_sizes"].cpu(), prompt["reshaped_input_sizes"].cpu())[0]
        return paint_labels(masks[:, 0].numpy().astype(bool), categories, scores, boxes)

