"""Farsight captioners: the semantic captioner on synthetic and rendered frames, BLIP's plumbing
on a tiny random model."""

from __future__ import annotations

import numpy as np
import pytest

from voronav.perception.captioner import SemanticCaptionConfig, SemanticCaptioner, natural_name, plural

NAMES = ["void", "floor", "wall", "ceiling", "door", "window", "Bed", "Dresser", "FloorLamp", "Chair", "HousePlant",
         "Toilet"]
H, W = 60, 80


def label(name: str) -> int:
    return NAMES.index(name)


def frame(objects: list[tuple[str, tuple[slice, slice], float]]) -> dict:
    """Wall at 2 m everywhere, then each object (class, (rows, cols), depth m; 0 = no reading)
    painted as its own instance."""
    semantic = np.full((H, W), label("wall"), np.int32)
    instance = np.zeros((H, W), np.int32)
    depth = np.full((H, W, 1), 2.0, np.float32)
    for k, (name, where, d) in enumerate(objects, start=1):
        semantic[where], instance[where], depth[where] = label(name), k, d
    return {"semantic": semantic, "instance": instance, "depth": depth}


CAP = SemanticCaptioner(NAMES, SemanticCaptionConfig(stride=1, min_pixel_fraction=0.005))


@pytest.mark.parametrize(
    "name, words",
    [("HousePlant", "house plant"), ("TVStand", "tv stand"), ("CounterTop", "countertop"), ("ArmChair", "armchair"),
     ("GarbageCan", "garbage can"), ("CD", "cd"), ("floor", "floor")],
)
def test_natural_name(name, words):
    assert natural_name(name) == words


@pytest.mark.parametrize("noun, many", [("chair", "chairs"), ("garbage can", "garbage cans"), ("box", "boxes"),
                                        ("shelf", "shelves"), ("dish sponge", "dish sponges"), ("candy", "candies")])
def test_plural(noun, many):
    assert plural(noun) == many


def test_caption_names_near_far_and_beyond_range():
    obs = frame([
        ("Bed", (slice(30, 60), slice(0, 40)), 1.5),
        ("Dresser", (slice(20, 40), slice(50, 70)), 2.0),
        ("FloorLamp", (slice(10, 20), slice(42, 48)), 0.0),  # beyond the depth range: no reading
    ])
    assert CAP.caption(obs) == "a bedroom view with a bed and a dresser nearby, a floor lamp in the distance"


def test_caption_counts_instances_and_bands_by_depth():
    obs = frame([
        ("Chair", (slice(0, 20), slice(0, 20)), 3.5),
        ("Chair", (slice(0, 20), slice(30, 45)), 3.9),
        ("HousePlant", (slice(40, 60), slice(60, 80)), 1.0),
    ])
    assert CAP.caption(obs) == "a view with a house plant nearby, two chairs further ahead"


def test_caption_without_instance_frame_names_each_class_once():
    obs = frame([("Chair", (slice(0, 20), slice(0, 20)), 3.5), ("Chair", (slice(0, 20), slice(30, 45)), 3.5)])
    del obs["instance"]
    assert CAP.caption(obs) == "a view with a chair further ahead"


def test_caption_is_sorted_by_area_and_drops_specks():
    obs = frame([
        ("Chair", (slice(0, 10), slice(0, 10)), 1.0),
        ("Toilet", (slice(20, 50), slice(20, 50)), 1.0),
        ("HousePlant", (slice(55, 56), slice(0, 3)), 1.0),  # 3 pixels < 0.5 % of the frame
    ])
    assert CAP.caption(obs) == "a bathroom view with a toilet and a chair nearby"


def test_mostly_unmeasured_object_is_in_the_distance():
    # The upper half of the bed lies beyond the depth range.
    obs = frame([("Bed", (slice(10, 50), slice(0, 40)), 4.0)])
    obs["depth"][10:31, 0:40] = 0.0
    assert CAP.caption(obs).endswith("a bed in the distance")


def test_structure_only_gives_empty_caption_and_doorway_is_named():
    assert CAP.caption(frame([])) == ""
    assert CAP.caption(frame([("door", (slice(0, 60), slice(30, 45)), 3.0)])) == "a view with a doorway further ahead"


def test_bad_observation_is_reported():
    with pytest.raises(KeyError, match="semantic"):
        CAP.caption({"depth": np.zeros((H, W, 1))})
    obs = frame([])
    obs["semantic"][0, 0] = len(NAMES)
    with pytest.raises(ValueError, match="label ids"):
        CAP.caption(obs)
    with pytest.raises(ValueError, match="min_pixel_fraction"):
        SemanticCaptionConfig(min_pixel_fraction=1.5)


def test_rendered_views_name_only_visible_classes():
    from voronav.geometry.camera import CameraConfig
    from voronav.sim.env import TURN_RIGHT, EnvConfig, ObjectNavEnv
    from voronav.sim.episodes import sample_episodes
    from voronav.sim.sources import load_houses

    house = load_houses("generated:1:2")[0]
    env = ObjectNavEnv(house, EnvConfig(camera=CameraConfig(width=80, height=60)))
    obs, _ = env.reset(options={"episode": sample_episodes([house], 1, seed=0).episodes[0]})
    captioner = SemanticCaptioner(env.vocab.names)
    captions = []
    for _ in range(12):
        caption = captioner.caption(obs)
        visible = {natural_name(env.vocab.names[i]) for i in np.unique(obs["semantic"])}
        for group in captioner.groups(obs):
            assert group.word in visible | {"doorway"}
        assert caption == captioner.caption(obs)  # deterministic
        captions.append(caption)
        obs, *_ = env.step(TURN_RIGHT)
    assert any(captions)


# -- BLIP ----------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def tiny_blip(tmp_path_factory):
    """A random BLIP with tiny text and vision towers, saved with its processor."""
    pytest.importorskip("torch")
    transformers = pytest.importorskip("transformers")
    import torch
    from transformers.models.blip.configuration_blip import BlipTextConfig, BlipVisionConfig

    folder = tmp_path_factory.mktemp("blip")
    vocab = folder / "vocab.txt"
    vocab.write_text("\n".join(["[PAD]", "[UNK]", "[CLS]", "[SEP]", "[MASK]", "[DEC]", "a", "bed", "room", "chair"]))
    tokenizer = transformers.BertTokenizer(str(vocab), bos_token="[DEC]")
    text = BlipTextConfig(vocab_size=10, hidden_size=16, intermediate_size=32, num_hidden_layers=1,
                          num_attention_heads=2, encoder_hidden_size=16, max_position_embeddings=32,
                          bos_token_id=tokenizer.bos_token_id, sep_token_id=tokenizer.sep_token_id,
                          pad_token_id=tokenizer.pad_token_id, eos_token_id=tokenizer.sep_token_id)
    vision = BlipVisionConfig(hidden_size=16, intermediate_size=32, num_hidden_layers=1, num_attention_heads=2,
                              image_size=32, patch_size=8)
    torch.manual_seed(0)
    model = transformers.BlipForConditionalGeneration(
        transformers.BlipConfig(text_config=text.to_dict(), vision_config=vision.to_dict(), projection_dim=16))
    processor = transformers.BlipProcessor(
        image_processor=transformers.BlipImageProcessor(size={"height": 32, "width": 32}), tokenizer=tokenizer)
    model.save_pretrained(folder / "model")
    processor.save_pretrained(folder / "model")
    return folder / "model"


def test_blip_captions_a_simulator_frame(tiny_blip):
    from voronav.geometry.camera import CameraConfig
    from voronav.perception.captioner import BlipCaptioner

    cam = CameraConfig()
    rgb = np.random.default_rng(0).integers(0, 256, (cam.height, cam.width, 3), dtype=np.uint8)
    captioner = BlipCaptioner(tiny_blip, max_new_tokens=4)
    caption = captioner.caption({"rgb": rgb})
    assert isinstance(caption, str)
    assert caption == captioner.caption({"rgb": rgb})
    assert set(caption.split()) <= {"a", "bed", "room", "chair"}
    with pytest.raises(ValueError, match="uint8"):
        captioner.caption({"rgb": rgb.astype(np.float32)})


def test_blip_without_weights_says_how_to_get_them(tmp_path):
    pytest.importorskip("transformers")
    from voronav.perception.captioner import BlipCaptioner

    with pytest.raises(FileNotFoundError, match="huggingface-cli download"):
        BlipCaptioner(tmp_path / "nowhere")
