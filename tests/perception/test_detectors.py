"""Detectors: the noisy ground truth's error model, Grounded-SAM's post-processing, and its
plumbing on tiny random Grounding DINO and SAM models."""

from __future__ import annotations

import math

import numpy as np
import pytest

from voronav.perception.detector import GroundTruthDetector
from voronav.perception.grounded_sam import boxes_from_logits, paint_labels, prompt_tokens
from voronav.perception.noisy_detector import NoiseConfig, NoisyGroundTruthDetector

NAMES = ["void", "floor", "wall", "ceiling", "door", "window", "Sofa", "Chair", "Bed", "HousePlant", "Box"]
CATEGORIES = ("chair", "bed", "plant", "sofa")
SOFA, CHAIR, BED, PLANT = (CATEGORIES.index(c) for c in ("sofa", "chair", "bed", "plant"))


def frame(types: list[str], side: int = 4) -> dict:
    """A row of side x side blocks on a wall, block k = instance k + 1 of class types[k]."""
    h, w = side, side * len(types)
    semantic = np.full((h, w), NAMES.index("wall"), np.int32)
    instance = np.zeros((h, w), np.int32)
    for k, t in enumerate(types):
        semantic[:, k * side:(k + 1) * side] = NAMES.index(t)
        instance[:, k * side:(k + 1) * side] = k + 1
    return {"semantic": semantic, "instance": instance}


def block_labels(labels: np.ndarray, n: int, side: int = 4) -> list[int]:
    """The label of each block (blocks are painted whole)."""
    blocks = labels.reshape(side, n, side).transpose(1, 0, 2).reshape(n, -1)
    assert (blocks == blocks[:, :1]).all()
    return blocks[:, 0].tolist()


def noisy(**rates) -> NoisyGroundTruthDetector:
    base = dict(p_miss=0.0, p_confuse=0.0, p_false_positive=0.0)
    return NoisyGroundTruthDetector(NAMES, CATEGORIES, NoiseConfig(**{**base, **rates}), seed=3)


def test_without_noise_it_is_the_ground_truth():
    obs = frame(["Sofa", "Chair", "Bed", "HousePlant", "Box"])
    np.testing.assert_array_equal(noisy().labels(obs), GroundTruthDetector(NAMES, CATEGORIES).labels(obs))
    assert noisy().labels(obs).dtype == np.int32


def test_certain_miss_removes_every_categorised_object():
    obs = frame(["Sofa", "Chair", "Box"])
    det = noisy(p_miss=1.0)
    assert block_labels(det.labels(obs), 3) == [-1, -1, -1]
    assert sorted(det.last_events.missed) == [1, 2]  # the box has no category to miss


def test_certain_confusion_uses_the_table_both_ways():
    det = NoisyGroundTruthDetector(NAMES, CATEGORIES, NoiseConfig(
        p_miss=0.0, p_confuse=1.0, p_false_positive=0.0, confusions=(("sofa", "chair"), ("bed", "sink"))), seed=0)
    # "sink" is not a map category here, so the bed and the plant have no partner.
    got = block_labels(det.labels(frame(["Sofa", "Chair", "Bed", "HousePlant"])), 4)
    assert got == [CHAIR, SOFA, BED, PLANT]
    assert det.last_events.confused == {1: (SOFA, CHAIR), 2: (CHAIR, SOFA)}


def test_certain_false_positive_paints_one_object_as_another_category():
    obs = frame(["Sofa", "Chair", "Box"])
    det = noisy(p_false_positive=1.0)
    truth = block_labels(GroundTruthDetector(NAMES, CATEGORIES).labels(obs), 3)
    for _ in range(10):
        got = block_labels(det.labels(obs), 3)
        changed = [k for k in range(3) if got[k] != truth[k]]
        assert len(changed) == 1 and got[changed[0]] >= 0
        (inst, (true, painted)), = det.last_events.false_positive.items()
        assert inst == changed[0] + 1 and painted == got[changed[0]] != true


def test_miss_rate_matches_the_configured_probability():
    det = noisy(p_miss=0.3)
    obs = frame(["Chair"] * 400, side=1)
    misses = sum(block_labels(det.labels(obs), 400, side=1).count(-1) for _ in range(5))
    assert misses / 2000 == pytest.approx(0.3, abs=0.04)


def test_noise_is_reproducible_from_seed_and_frame_sequence():
    frames = [frame(["Sofa", "Chair", "Bed", "HousePlant"] * 5) for _ in range(6)]
    config = NoiseConfig(p_miss=0.3, p_confuse=0.3, p_false_positive=0.5)

    def run(det):
        return [det.labels(f) for f in frames]

    a = NoisyGroundTruthDetector(NAMES, CATEGORIES, config, seed=7)
    first = run(a)
    np.testing.assert_array_equal(first, run(NoisyGroundTruthDetector(NAMES, CATEGORIES, config, seed=7)))
    a.reset(7)
    np.testing.assert_array_equal(first, run(a))
    a.reset(8)
    assert not np.array_equal(first, run(a))
    # Per-frame draws: the same view twice in a row is not labelled the same way.
    assert any(not np.array_equal(first[i], first[i + 1]) for i in range(5))


def test_persistent_noise_fails_on_the_same_objects_every_frame():
    det = NoisyGroundTruthDetector(NAMES, CATEGORIES, NoiseConfig(p_miss=0.5, p_confuse=0.0, p_false_positive=0.0,
                                                                  per_frame=False), seed=1)
    obs = frame(["Chair"] * 50, side=1)
    runs = [det.labels(obs) for _ in range(4)]
    for r in runs[1:]:
        np.testing.assert_array_equal(r, runs[0])
    assert 0 < (runs[0] == -1).sum() < 50


def test_noisy_detector_reports_bad_input():
    with pytest.raises(KeyError, match="instance"):
        noisy().labels({"semantic": np.zeros((2, 2), np.int32)})
    with pytest.raises(ValueError, match="p_miss"):
        NoiseConfig(p_miss=1.5)
    with pytest.raises(ValueError, match="seed"):
        noisy().reset(-1)


# -- Grounded-SAM post-processing -----------------------------------------------------------


@pytest.fixture(scope="module")
def tokenizer(tmp_path_factory):
    transformers = pytest.importorskip("transformers")
    vocab = tmp_path_factory.mktemp("vocab") / "vocab.txt"
    vocab.write_text("\n".join(["[PAD]", "[UNK]", "[CLS]", "[SEP]", "[MASK]", ".", "bed", "chair", "sofa", "plant",
                                "dining", "table", "tv"]))
    return transformers.BertTokenizer(str(vocab))


def test_prompt_tokens_match_the_joined_prompt(tokenizer):
    ids, owner = prompt_tokens(tokenizer, ["bed", "Dining Table", "chair"])
    assert ids == tokenizer("bed. dining table. chair.")["input_ids"]
    words = tokenizer.convert_ids_to_tokens(ids)
    assert words == ["[CLS]", "bed", ".", "dining", "table", ".", "chair", ".", "[SEP]"]
    assert owner.tolist() == [-1, 0, -1, 1, 1, -1, 2, -1, -1]


def test_boxes_from_logits_keeps_confident_queries_with_their_category():
    owner = np.array([-1, 0, -1, 1, 1, -1, -1])  # [CLS] bed . dining table . [SEP]
    logits = np.full((3, 10), -9.0)
    logits[0, 4] = 2.0  # query 0: "table" token -> category 1
    logits[1, 1] = 0.1  # query 1: "bed" at probability 0.52 < box threshold
    logits[2, 0] = 5.0  # query 2: a confident box, but only the [CLS] token lights up: no category
    boxes = np.array([[0.5, 0.25, 0.5, 0.5], [0.5, 0.5, 1.0, 1.0], [0.5, 0.5, 0.2, 0.2]])
    got, cats, scores = boxes_from_logits(logits, boxes, owner, 2, 0.6, 0.25, (40, 80))
    np.testing.assert_allclose(got, [[20.0, 0.0, 60.0, 20.0]])
    assert cats.tolist() == [1]
    assert scores[0] == pytest.approx(1 / (1 + math.exp(-2.0)))
    with pytest.raises(ValueError, match="logits"):
        boxes_from_logits(logits[:, :3], boxes, owner, 2, 0.6, 0.25, (40, 80))


def test_paint_labels_higher_score_wins_and_masks_stay_in_their_box():
    masks = np.zeros((2, 6, 8), bool)
    masks[0, :, :5] = True
    masks[1, 2:, 3:] = True
    labels = paint_labels(masks, np.array([4, 2]), np.array([0.9, 0.5]))
    assert labels.dtype == np.int32 and labels.shape == (6, 8)
    assert (labels[:, :5] == 4).all() and (labels[2:, 5:] == 2).all() and (labels[:2, 5:] == -1).all()
    clipped = paint_labels(masks, np.array([4, 2]), np.array([0.9, 0.5]), boxes=np.array([[0, 0, 2, 6], [3, 2, 8, 6]]))
    assert (clipped[:, :2] == 4).all() and (clipped[2:, 3:] == 2).all() and (clipped[:2, 2:] == -1).all()


# -- Grounded-SAM on tiny random models -----------------------------------------------------


@pytest.fixture(scope="module")
def tiny_models(tmp_path_factory, tokenizer):
    """Random Grounding DINO (Swin + BERT towers) and SAM, a few thousand weights each,
    saved with their processors the way downloaded weights are laid out."""
    pytest.importorskip("torch")
    import torch
    import transformers
    from transformers.models.grounding_dino.image_processing_pil_grounding_dino import GroundingDinoImageProcessorPil
    from transformers.models.sam.configuration_sam import SamMaskDecoderConfig, SamPromptEncoderConfig, SamVisionConfig
    from transformers.models.sam.image_processing_pil_sam import SamImageProcessorPil

    folder = tmp_path_factory.mktemp("grounded_sam")
    torch.manual_seed(0)
    swin = transformers.SwinConfig(window_size=7, embed_dim=8, depths=[1, 1, 1, 1], num_heads=[1, 1, 1, 1],
                                   image_size=32, out_indices=[2, 3, 4])
    bert = transformers.BertConfig(vocab_size=tokenizer.vocab_size, hidden_size=16, num_hidden_layers=1,
                                   num_attention_heads=2, intermediate_size=32, max_position_embeddings=64)
    # d_model 32: the input projections' GroupNorm has 32 groups. Two decoder layers: the box
    # heads of later layers are tied to the first.
    dino = transformers.GroundingDinoForObjectDetection(transformers.GroundingDinoConfig(
        backbone_config=swin, text_config=bert, d_model=32, num_queries=6, encoder_layers=1, decoder_layers=2,
        encoder_ffn_dim=32, decoder_ffn_dim=32, encoder_attention_heads=2, decoder_attention_heads=2, max_text_len=32))
    dino.save_pretrained(folder / "dino")
    transformers.GroundingDinoProcessor(
        image_processor=GroundingDinoImageProcessorPil(size={"shortest_edge": 96, "longest_edge": 128}),
        tokenizer=tokenizer).save_pretrained(folder / "dino")

    sam = transformers.SamModel(transformers.SamConfig(
        vision_config=SamVisionConfig(hidden_size=16, output_channels=16, num_hidden_layers=2, num_attention_heads=2,
                                      image_size=64, patch_size=8, window_size=4, global_attn_indexes=[1],
                                      num_pos_feats=8, mlp_dim=32),
        prompt_encoder_config=SamPromptEncoderConfig(hidden_size=16, image_size=64, patch_size=8,
                                                     mask_input_channels=4),
        mask_decoder_config=SamMaskDecoderConfig(hidden_size=16, mlp_dim=32, num_hidden_layers=1,
                                                 num_attention_heads=2, iou_head_hidden_dim=16)))
    sam.save_pretrained(folder / "sam")
    transformers.SamProcessor(image_processor=SamImageProcessorPil(
        size={"longest_edge": 64}, pad_size={"height": 64, "width": 64}, mask_size={"longest_edge": 16},
        mask_pad_size={"height": 16, "width": 16})).save_pretrained(folder / "sam")
    return folder / "dino", folder / "sam"


def test_grounded_sam_label_image_feeds_the_semantic_map(tiny_models):
    from voronav.geometry.camera import CameraConfig
    from voronav.geometry.pose import Pose
    from voronav.mapping.config import MapConfig
    from voronav.mapping.semantic_map import SemanticMap
    from voronav.mapping.synthetic import BoxRoom, render_box_room
    from voronav.perception.grounded_sam import GroundedSAMDetector

    dino, sam = tiny_models
    categories = ("bed", "chair", "sofa", "plant", "tv", "dining table")
    # Thresholds 0: every query of the random model becomes a detection.
    det = GroundedSAMDetector(dino, sam, categories, box_threshold=0.0, text_threshold=0.0)
    cam = CameraConfig(width=160, height=120)
    rgb = np.random.default_rng(1).integers(0, 256, (cam.height, cam.width, 3), dtype=np.uint8)
    labels = det.labels({"rgb": rgb})
    assert labels.shape == (cam.height, cam.width) and labels.dtype == np.int32
    assert labels.min() >= -1 and labels.max() < len(categories) and (labels >= 0).any()
    np.testing.assert_array_equal(labels, det.labels({"rgb": rgb}))

    pose = Pose(0.0, 0.0, 0.0, math.radians(-30))
    depth, _ = render_box_room(BoxRoom(-3.0, -3.0, 3.0, 3.0), cam, pose)
    m = SemanticMap.create(MapConfig(size_m=8.0, categories=categories), cam, 0.0, 0.0)
    m.update(depth, pose, labels)
    seen = {categories[k] for k in np.unique(labels[(labels >= 0) & (depth > 0)])}
    on_map = {c for c in categories if m.category_mask(c).any()}
    assert on_map and on_map <= seen

    nothing = GroundedSAMDetector(dino, sam, categories, box_threshold=1.0)
    assert (nothing.labels({"rgb": rgb}) == -1).all()
    with pytest.raises(ValueError, match="rgb"):
        det.labels({"rgb": rgb[..., 0]})


def test_grounded_sam_without_weights_says_how_to_get_them(tmp_path):
    pytest.importorskip("transformers")
    from voronav.perception.grounded_sam import GroundedSAMDetector

    with pytest.raises(FileNotFoundError, match="grounding-dino"):
        GroundedSAMDetector(tmp_path / "no_dino", tmp_path / "no_sam", ("bed",))
