"""The concept-space views and widgets (snnpb.book.concept_views, snnpb.book.widgets): PCA <-> PB mapping, blends, scenes, the controls (no kernel)."""

import numpy as np
import pytest

from snnpb.book import concept_views as V
from snnpb.book import live_views as L
from snnpb.book import widgets as W
from snnpb.interactions import ALL_LABELS


@pytest.fixture(scope="module")
def space():
    return V.ConceptSpace.load()  # the shipped Block 4 network, hue + linear, seed 0


def test_pca_coordinates_and_pb_vectors_map_onto_each_other(space):
    assert np.allclose(space.to_pcs(space.vectors[0]), space.pca.scores[0])
    for label in ALL_LABELS:
        u = space.vector(label)
        assert np.allclose(space.to_pb(space.to_pcs(u)), u, atol=1e-12)
    s = np.array([0.3, -0.2, 0.1, 0.0, 0.05, -0.4])
    assert np.allclose(space.to_pcs(space.to_pb(s)), s, atol=1e-12)


def test_nearest_concepts_and_blend_endpoints(space):
    near = space.nearest(space.vector("orientto-cyan+0"), k=3)
    assert near[0] == ("orientto-cyan+0", 0.0) and near[1][1] <= near[2][1]
    a, b = space.vector("orientto-cyan+0"), space.vector("moveto-green")
    assert np.array_equal(V.blend(a, b, 0.0), a) and np.array_equal(V.blend(a, b, 1.0), b)
    assert np.allclose(V.blend(a, b, 0.25), a + 0.25 * (b - a))
    lo, hi = space.slider_ranges().T
    assert (lo < space.pca.scores.min(0)).all() and (hi > space.pca.scores.max(0)).all()


def test_blend_endpoints_behave_as_the_endpoint_concepts(space):
    scene = V.preset_scene("green left, cyan right")
    sweep = V.blend_episodes(space, "orientto-cyan+0", "moveto-green", [0.0, 1.0], scene, steps=120)
    for e, label in enumerate(["orientto-cyan+0", "moveto-green"]):
        alone = V.pb_episode(space.net, space.vector(label), scene, steps=120)
        # float32 sums round differently in a batch than alone: close, not bit for bit
        assert np.allclose(sweep.pose[:, e], alone.pose[:, 0], atol=0.02)


def test_moveto_green_ends_at_the_green_object(space):
    scene = V.preset_scene("green left, cyan right")
    rec = V.pb_episode(space.net, space.vector("moveto-green"), scene)
    green, cyan = V.object_distances(rec, scene)
    assert green < 40 < cyan


def test_edited_scene_places_objects_where_asked():
    scene = V.edited_scene("yellow", (80.0, -20.0), "blue", (50.0, 45.0))
    assert np.allclose(scene.positions[0], [[80, -20], [50, 45]]) and scene.present[0].all()
    assert np.allclose(np.degrees(scene.hues[0]), [60, 240])
    alone = V.edited_scene("yellow", (80.0, -20.0), "none", (50.0, 45.0))
    assert alone.present[0].tolist() == [True, False]
    with pytest.raises(ValueError, match="another colour"):
        V.edited_scene("cyan", (80, 0), "cyan", (50, 45))
    with pytest.raises(ValueError, match="overlaps the robot"):
        V.edited_scene("cyan", (10, 5), None)
    with pytest.raises(ValueError, match="overlap"):
        V.edited_scene("cyan", (80, 0), "blue", (85, 3))
    with pytest.raises(ValueError, match="unknown kind"):
        V.editor_label("turnto", "cyan")
    assert V.editor_label("orientto+18", "blue") == "orientto-blue+18"


def test_explorer_menu_sliders_and_modes(space):
    ex = W.PBExplorer(space, concept="moveto-green", render=False)
    assert np.array_equal(ex.u, space.vector("moveto-green"))
    ex.concept.value = "orientto-blue-30"  # the menu sets the exact recognised vector ...
    assert np.array_equal(ex.u, space.vector("orientto-blue-30"))
    assert np.allclose(ex.slider_values(), space.to_pcs(ex.u))  # ... and the sliders to its coordinates
    assert ex.renders == 1
    ex.sliders[0].value += 0.2  # a slider moves the vector along the first principal axis
    assert ex.concept.value == ex.CUSTOM
    assert np.allclose(ex.u, space.vector("orientto-blue-30") + 0.2 * space.pca.components[0])
    assert np.allclose(ex.u, space.to_pb(ex.slider_values()))
    before = ex.u
    ex.mode.value = "raw PB dimensions"  # the same vector in raw coordinates
    assert np.allclose(ex.slider_values(), before) and np.array_equal(ex.u, before)
    assert ex.sliders[0].description == "PB 1"
    ex.sliders[2].value = 0.1
    assert ex.u[2] == 0.1 and np.allclose(np.delete(ex.u, 2), np.delete(before, 2))
    ex.set_vector(space.vector("moveto-cyan"))
    assert ex.concept.value == "moveto-cyan"


def test_widgets_draw_without_a_kernel(space):
    ex = W.PBExplorer(space, concept="moveto-green")
    assert ex.renders == 1 and ex.image.value[:8] == b"\x89PNG\r\n\x1a\n"
    bundle = ex._repr_mimebundle_()
    assert "model_id" in bundle["application/vnd.jupyter.widget-view+json"]
    assert "running Jupyter kernel" in bundle["text/plain"]
    ed = W.SceneEditor(space)
    ed.dummy_colour.value = "green"  # same colour as the target: refused, message shown, figure kept
    assert "another colour" in ed.message.value and ed.renders == 1
    with ed.holding():  # several changes, one redraw
        ed.dummy_colour.value = "blue"
        ed.target_x.value, ed.target_y.value = 90.0, -10.0
    assert ed.renders == 2 and ed.message.value == ""
    assert np.allclose(ed.scene().positions[0, 0], (90, -10))
    bl = W.ConceptBlender(space, render=False)
    bl.w.value = 1.0
    assert np.array_equal(bl.u, space.vector(bl.b.value)) and bl.renders == 1


# --- live redraws, the model's policy, slider steps, the busy cue, the editor's arena (issue 14) ---


def test_episodes_run_on_the_imitation_tests_policy(space):
    from snnpb.episodes import run_episodes
    from snnpb.imitation import NetworkPolicy

    scene = V.preset_scene("green left, cyan right").subset([0, 0])
    u = np.stack([space.vector("moveto-green"), space.vector("orientto-cyan+18")])
    record = V.pb_episodes(space.net, u, scene, 200)
    direct, _ = run_episodes(scene, NetworkPolicy(space.net.model, u), 200)
    assert np.array_equal(record.pose, direct.pose) and np.array_equal(record.speeds, direct.speeds)
    assert not hasattr(V, "LinearNetworkPolicy")  # one implementation of Eq. (7)-(9): the model's


def test_map_is_network_speeds_for_any_vector(space):
    from snnpb.analysis.behaviour import DIRECTIONS_DEG, HUES_40_DEG, MAP_DISTANCE, network_speeds

    hh, th = np.meshgrid(np.asarray(HUES_40_DEG, float), np.asarray(DIRECTIONS_DEG, float), indexing="ij")
    for label in ("moveto-green", "orientto-blue-30"):
        u = space.vector(label)
        expect = network_speeds(space.net.model, V.torch.as_tensor(u), np.full(hh.shape, MAP_DISTANCE), th, hh)
        assert np.array_equal(V.hue_direction_speeds(space.net, u), expect)


def test_explorer_view_redraws_in_place_and_shows_the_new_episode(space):
    scene = V.preset_scene("green left, cyan right")
    view = L.ExplorerView(space, steps=120)
    first = view.png(u=space.vector("moveto-green"), scene=scene, title="a")
    assert first[:8] == b"\x89PNG\r\n\x1a\n" and view.builds == 1
    u = space.vector("orientto-cyan+18")
    second = view.png(u=u, scene=scene, title="b")
    assert view.builds == 1 and second != first  # same figure, new contents
    record = V.pb_episode(space.net, u, scene, steps=120)
    assert np.allclose(np.stack(view.parts["trail"].get_data(), axis=1), record.pose[:, 0, :2])
    assert np.allclose(view.parts["robot"].center, record.pose[-1, 0, :2])
    assert np.allclose(view.parts["map"].get_array(), V.turn_map(space.net, u)[..., 1].T)
    labels = [t.get_text() for t in view.parts["near"].get_yticklabels()]
    assert labels[-1] == "orientto-cyan+18"  # nearest first, drawn on top
    assert "b\nafter 120 steps" in view.parts["title"].get_text()
    view.png(u=u, scene=V.preset_scene("cyan alone, ahead"))
    assert view.builds == 2  # a new scene: a new figure
    width, height = view.fig.canvas.get_width_height()
    assert (width, height) == (
        round(V.VIEW_WIDTH * V.FIGURE_DPI),
        round(6.0 * V.FIGURE_DPI),
    )  # two rows, the book's width


def test_blend_view_runs_only_the_new_weight(space, monkeypatch):
    scene = V.preset_scene("green left, cyan right")
    view = L.BlendView(space, steps=100)
    view.png(label_a="orientto-cyan+0", label_b="moveto-green", w=0.5, scene=scene)
    calls = []
    real = L.blend_episodes
    monkeypatch.setattr(L, "blend_episodes", lambda *a, **k: calls.append(a[3]) or real(*a, **k))
    view.png(label_a="orientto-cyan+0", label_b="moveto-green", w=0.3, scene=scene)  # in the sweep: no run
    assert calls == [] and np.allclose(view.parts["trail"].get_data()[0], view.sweep.record.pose[:, 3, 0])
    view.png(label_a="orientto-cyan+0", label_b="moveto-green", w=0.25, scene=scene)
    assert len(calls) == 1 and list(calls[0]) == [0.25] and view.builds == 1
    assert view.parts["mark"].get_xdata()[0] == 0.25 and view.parts["trail"].get_label() == "w = 0.25"
    assert "w = 0.25" in [t.get_text() for t in view.parts["legend"].get_texts()]


def test_editor_runs_network_and_teacher_together_as_apart(space):
    scene = V.edited_scene("green", (80.0, 25.0), "cyan", (60.0, -40.0))
    record, net_hold, teacher_hold = V.editor_runs(space, "moveto-green", scene, 250)
    from snnpb.episodes import TeacherPolicy

    teacher_alone, hold = V.scored_run(scene, TeacherPolicy.for_interactions(["moveto-green"]), "moveto-green", 250)
    assert teacher_hold == hold and np.allclose(record.pose[:, 1], teacher_alone.pose[:, 0])
    net_alone = V.pb_episode(space.net, space.net.u("moveto-green"), scene, 250)
    assert np.allclose(record.pose[:, 0], net_alone.pose[:, 0], atol=1e-3) and net_hold >= 100


def test_explorer_slider_steps_and_room_to_drag(space):
    ex = W.PBExplorer(space, concept="moveto-green", render=False)
    for label in ("moveto-green", "orientto-magenta+30", "orientto-blue-30"):
        for mode in ("principal components", "raw PB dimensions"):
            ex.mode.value = mode
            ex.concept.value = label
            for s in ex.sliders:
                span = s.max - s.min
                assert s.step == pytest.approx(span / W.SLIDER_STEPS)  # a key press: 1/50 of the range
                # the recognised vector sits >= 20% of the range from either end: a 60 px drag on a
                # ~300 px track does not reach the end
                assert min(s.value - s.min, s.max - s.value) >= 0.2 * span - 1e-9
    assert ex.sliders[0].layout.width == W.SLIDER_WIDTH


def test_busy_cue_is_shown_while_drawing_and_playing(space, monkeypatch):
    bl = W.ConceptBlender(space, render=False)
    seen = []
    bl.status.observe(lambda ch: seen.append((ch["new"], bl.busy)), names="value")
    bl.w.value = 0.3
    assert seen == [(W.BUSY, True), ("", False)] and bl.renders == 1
    assert "from (w = 0)" in bl.a.description and bl.a.style.description_width == "initial"
    ex = W.PBExplorer(space, concept="moveto-green", steps=30, render=False)
    during = []

    def fake_playback():
        during.append((ex.play.description, ex.play.disabled, ex.busy, ex.status.value))
        return "player"

    monkeypatch.setattr(ex, "playback", fake_playback)
    ex._play()
    assert during == [(ex.PLAYING, True, True, during[0][3])] and "animation" in during[0][3]
    assert (ex.play.description, ex.play.disabled, ex.busy, ex.status.value) == (ex.PLAY, False, False, "")


def test_scene_editor_keeps_objects_in_the_arena_and_says_why(space):
    (x_lo, x_hi), (y_lo, y_hi) = V.object_bounds()
    r = V.WorldConfig().object_radius
    assert (x_lo - r, x_hi + r, y_lo - r, y_hi + r) == V.ARENA  # an object at a bound touches the edge
    ed = W.SceneEditor(space, target_xy=(200.0, 30.0), render=False)
    assert ed.target_x.value == x_hi and ed.target_y.value == 30.0
    assert "placed at" in ed.note.value and "inside the arena" in ed.note.value
    assert ed.target_x.min == x_lo and ed.dummy_y.max == y_hi and ed.target_x.step == W.SceneEditor.POSITION_STEP
    ed.target_x.value = 100.0  # back inside: the note goes
    assert ed.note.value == ""
    ed.place("dummy", (-120.0, -300.0))
    assert (ed.dummy_x.value, ed.dummy_y.value) == (x_lo, y_lo) and "dummy was asked for" in ed.note.value
    ed.dummy_x.value = 40.0  # still at the lower y edge: said so
    assert "dummy is at the arena's edge (y)" in ed.note.value
    ed.dummy_colour.value = "none"  # no dummy, nothing to say about it
    assert ed.note.value == ""
    with pytest.raises(ValueError, match="target' or 'dummy"):
        ed.place("robot", (0, 0))
    assert V.clip_to_arena((50.0, 20.0)) == ((50.0, 20.0), "")


# --- the static page: stored steps, disabled controls, the note beside each widget ---


def test_blender_stores_every_step_and_follows_its_slider(space):
    from snnpb.book import static_page as S

    bl = W.ConceptBlender(space, w=0.5, render=False)
    stored = bl.store_steps()
    assert len(bl.stored.children) == len(bl.w.options) == W.ConceptBlender.BLEND_STEPS + 1
    assert 0 < stored < S.STORED_BUDGET and S.OFFLINE in bl.w._dom_classes
    assert bl.stored in bl.widget.children and bl.image not in bl.widget.children
    assert bl.stored.selected_index == bl.w.index == 10
    bl.w.value = 0.25  # in the kernel too: the stored figure, no new drawing
    assert bl.image.value == bl.stored.children[5].value and bl.renders == 0
    bl.b.value = "moveto-green"  # a menu: the stored figures no longer apply, live again
    assert bl.stored is None and bl.image in bl.widget.children and bl.renders == 1
    assert S.OFFLINE not in bl.w._dom_classes


def test_static_page_disables_what_cannot_work_and_says_so(space):
    from ipywidgets.embed import embed_data

    from snnpb.book import static_page as S

    bl = W.ConceptBlender(space, render=False)
    bl.store_steps()
    ed = W.SceneEditor(space, render=False)
    data = embed_data(views=[bl.widget, ed.widget])
    state = data["manager_state"]
    assert S.disable_static_controls(state) > 0
    models = state["state"]
    assert not models[bl.w.model_id]["state"].get("disabled")  # works offline
    assert models[bl.a.model_id]["state"]["disabled"] is True
    assert models[ed.target_x.model_id]["state"]["disabled"] is True
    links = [("in JupyterLab on your machine", "intro.html#set-up")]
    note = S.static_note(state, bl.widget.model_id, links)
    assert "blend weight w" in note and 'href="intro.html#set-up"' in note
    note = S.static_note(state, ed.widget.model_id, links)
    assert "greyed out" in note and "slider works" not in note
