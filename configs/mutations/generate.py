#!/usr/bin/env python3
"""Generate the config mutation corpus (issue 8): one broken invariant per file.

Each mutation starts from a shipped robot in ../robots/, applies one textual edit and
writes `<name>.toml` here, whose first line is `# expect: <field path>`, the path the
validator's error must name. `tests/config_mutations.rs` loads every file and asserts
that it is rejected with that path and without a panic. Re-run after changing a robot:

    python3 configs/mutations/generate.py
"""

import pathlib
import re

HERE = pathlib.Path(__file__).resolve().parent
ROBOTS = HERE.parent / "robots"


def line_index(lines, key, nth=0):
    """Index of the nth line whose key (before `=`) is `key`."""
    hits = [i for i, l in enumerate(lines) if re.match(rf"\s*{re.escape(key)}\s*=", l)]
    if nth >= len(hits):
        raise KeyError(f"{key}[{nth}] not found")
    return hits[nth]


def set_value(key, value, nth=0):
    def f(lines):
        i = line_index(lines, key, nth)
        lines[i] = f"{key} = {value}"
        return lines
    return f


def rename_key(key, new, nth=0):
    def f(lines):
        i = line_index(lines, key, nth)
        lines[i] = lines[i].replace(key, new, 1)
        return lines
    return f


def delete_key(key, nth=0):
    def f(lines):
        del lines[line_index(lines, key, nth)]
        return lines
    return f


def insert_after_header(header, text, nth=0):
    def f(lines):
        hits = [i for i, l in enumerate(lines) if l.strip().startswith(header)]
        lines.insert(hits[nth] + 1, text)
        return lines
    return f


def insert_top(text):
    def f(lines):
        i = line_index(lines, "name")
        lines.insert(i + 1, text)
        return lines
    return f


def tables(lines, header):
    """(start, end) line ranges of every `header` table (up to the next header)."""
    starts = [i for i, l in enumerate(lines) if l.strip().startswith(header)]
    out = []
    for s in starts:
        e = s + 1
        while e < len(lines) and not lines[e].lstrip().startswith("["):
            e += 1
        out.append((s, e))
    return out


def delete_table(header, nth=0):
    def f(lines):
        s, e = tables(lines, header)[nth]
        del lines[s:e]
        return lines
    return f


def keep_cables(k):
    def f(lines):
        for s, e in reversed(tables(lines, "[[cables]]")[k:]):
            del lines[s:e]
        return lines
    return f


def add_cables(total):
    """Append copies of cable 0 with shifted, distinct anchors up to `total` cables."""
    def f(lines):
        spans = tables(lines, "[[cables]]")
        s, e = spans[0]
        block = lines[s:e]
        have = len(spans)
        for j in range(have, total):
            new = []
            for l in block:
                if re.match(r"\s*anchor_in_world_m\s*=", l):
                    vals = re.search(r"\[(.*?)\]", l).group(1).split(",")
                    vals[0] = str(float(vals[0]) + 10.0 * j)
                    l = "anchor_in_world_m = [" + ", ".join(v.strip() for v in vals) + "]"
                elif re.match(r"\s*name\s*=", l):
                    l = f'name = "extra{j}"'
                new.append(l)
            lines.extend(new)
        return lines
    return f


def copy_value(key, src, dst):
    def f(lines):
        i = line_index(lines, key, src)
        j = line_index(lines, key, dst)
        lines[j] = lines[i].split("#")[0].rstrip()
        return lines
    return f


def replace_text(old, new):
    def f(lines):
        text = "\n".join(lines)
        assert old in text, old
        return text.replace(old, new, 1).split("\n")
    return f


P2 = "prototype_2dof"
SQ = "planar_square_4"
PR = "planar_rigid_4"
SC = "spatial_cube_4"
IP = "ipanema_8"
ST = "stadium_camera"

# (file stem, source robot, expected field path, edit)
MUTATIONS = [
    # missing fields
    ("missing_name", P2, "name", delete_key("name")),
    ("missing_motion", P2, "motion", delete_key("motion")),
    ("missing_home_pose", SC, "home_pose", delete_key("home_pose")),
    ("missing_platform_mass", P2, "platform.mass_kg", delete_key("mass_kg")),
    ("missing_gravity", SC, "platform.gravity_in_world_m_s2", delete_key("gravity_in_world_m_s2")),
    ("missing_platform_table", P2, "platform", delete_table("[platform]")),
    ("missing_collision_box", SQ, "collision_box", delete_table("[collision_box]")),
    ("missing_box_max", SQ, "collision_box.max_corner_in_world_m", delete_key("max_corner_in_world_m")),
    ("missing_cable_tension_max", SQ, "cables[1].tension_max_n", delete_key("tension_max_n", 1)),
    ("missing_cable_anchor", IP, "cables[5].anchor_in_world_m", delete_key("anchor_in_world_m", 5)),
    ("missing_cable_encoder", ST, "cables[3].encoder_counts_per_rev", delete_key("encoder_counts_per_rev", 3)),
    ("missing_cable_axial_damping", P2, "cables[2].axial_damping_n_s", delete_key("axial_damping_n_s", 2)),
    ("missing_safe_point_position", P2, "safe_points[0].position_in_world_m", delete_key("position_in_world_m")),
    ("missing_all_cables", P2, "cables", keep_cables(0)),
    ("missing_inertia_zz_rigid", PR, "platform.inertia_zz_kg_m2", delete_key("inertia_zz_kg_m2")),
    ("missing_inertia_matrix_rigid", IP, "platform.inertia_in_platform_kg_m2", delete_key("inertia_in_platform_kg_m2")),
    # unknown keys
    ("unknown_top_key", P2, "colour", insert_top('colour = "red"')),
    ("unknown_table", P2, "controller", lambda l: l + ["", "[controller]", "gain = 1.0"]),
    ("unknown_platform_key_typo", P2, "platform.mass_kgs", rename_key("mass_kg", "mass_kgs")),
    ("unknown_cable_key", SQ, "cables[2].tension_nominal_n", insert_after_header("[[cables]]", "tension_nominal_n = 40.0", 2)),
    ("unknown_box_key", SC, "collision_box.margin_m", insert_after_header("[collision_box]", "margin_m = 0.1")),
    ("unknown_safe_point_key", SC, "safe_points[0].radius_m", insert_after_header("[[safe_points]]", "radius_m = 0.1")),
    ("inertia_zz_on_point_mass", P2, "platform.inertia_zz_kg_m2", insert_after_header("[platform]", "inertia_zz_kg_m2 = 0.01")),
    ("inertia_matrix_on_planar_rigid", PR, "platform.inertia_in_platform_kg_m2",
     insert_after_header("[platform]", "inertia_in_platform_kg_m2 = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]")),
    ("inertia_zz_on_spatial_rigid", IP, "platform.inertia_zz_kg_m2", insert_after_header("[platform]", "inertia_zz_kg_m2 = 0.1")),
    ("inertia_matrix_on_spatial_point", SC, "platform.inertia_in_platform_kg_m2",
     insert_after_header("[platform]", "inertia_in_platform_kg_m2 = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]")),
    # wrong types
    ("type_name_integer", P2, "name", set_value("name", "5")),
    ("type_mass_string", P2, "platform.mass_kg", set_value("mass_kg", '"1.036"')),
    ("type_mass_bool", P2, "platform.mass_kg", set_value("mass_kg", "true")),
    ("type_tension_string", SQ, "cables[0].tension_max_n", set_value("tension_max_n", '"70"')),
    ("type_encoder_float", P2, "cables[0].encoder_counts_per_rev", set_value("encoder_counts_per_rev", "8192.5")),
    ("type_encoder_nan", P2, "cables[1].encoder_counts_per_rev", set_value("encoder_counts_per_rev", "nan", 1)),
    ("type_anchor_element_string", SQ, "cables[0].anchor_in_world_m[1]", set_value("anchor_in_world_m", '[-1.0, "1.0"]')),
    ("type_anchor_scalar", SQ, "cables[3].anchor_in_world_m", set_value("anchor_in_world_m", "1.0", 3)),
    ("type_home_pose_table", P2, "home_pose", set_value("home_pose", "{ x = 0.65, y = 0.85 }")),
    ("type_inertia_rows_not_arrays", IP, "platform.inertia_in_platform_kg_m2[0]",
     set_value("inertia_in_platform_kg_m2", "[1.0, 1.0, 1.0]")),
    ("type_safe_points_table", P2, "safe_points", replace_text("[[safe_points]]", "[safe_points]")),
    ("type_platform_scalar", P2, "platform", lambda l: insert_top("platform = 5")(delete_table("[platform]")(l))),
    ("type_motion_integer", P2, "motion", set_value("motion", "2")),
    # NaN / infinity
    ("nan_mass", P2, "platform.mass_kg", set_value("mass_kg", "nan")),
    ("inf_mass", SC, "platform.mass_kg", set_value("mass_kg", "inf")),
    ("nan_tension_min", SQ, "cables[2].tension_min_n", set_value("tension_min_n", "nan", 2)),
    ("inf_tension_max", SQ, "cables[3].tension_max_n", set_value("tension_max_n", "inf", 3)),
    ("nan_anchor", P2, "cables[0].anchor_in_world_m[0]", set_value("anchor_in_world_m", "[nan, 1.13]")),
    ("neg_inf_attachment", IP, "cables[4].attachment_in_platform_m[2]", set_value("attachment_in_platform_m", "[0.15, 0.15, -inf]", 4)),
    ("nan_gravity", P2, "platform.gravity_in_world_m_s2[1]", set_value("gravity_in_world_m_s2", "[0.0, nan]")),
    ("nan_home_pose", SC, "home_pose[2]", set_value("home_pose", "[1.0, -1.0, nan]")),
    ("nan_home_pose_rotation", IP, "home_pose[4]", set_value("home_pose", "[0.0, 0.0, 1.5, 0.0, nan, 0.0]")),
    ("nan_box_min", SQ, "collision_box.min_corner_in_world_m[0]", set_value("min_corner_in_world_m", "[nan, -0.98]")),
    ("inf_box_max", SC, "collision_box.max_corner_in_world_m[2]", set_value("max_corner_in_world_m", "[2.0, 0.0, inf]")),
    ("nan_safe_point", P2, "safe_points[0].position_in_world_m[1]", set_value("position_in_world_m", "[0.65, nan]")),
    ("nan_drum_radius", P2, "cables[1].drum_radius_m", set_value("drum_radius_m", "nan", 1)),
    ("inf_winch_inertia", P2, "cables[0].winch_inertia_kg_m2", set_value("winch_inertia_kg_m2", "inf")),
    ("nan_winch_damping", ST, "cables[2].winch_damping_nm_s_per_rad", set_value("winch_damping_nm_s_per_rad", "nan", 2)),
    ("inf_axial_stiffness", SC, "cables[1].axial_stiffness_n", set_value("axial_stiffness_n", "inf", 1)),
    ("nan_axial_damping", SC, "cables[3].axial_damping_n_s", set_value("axial_damping_n_s", "-nan", 3)),
    ("nan_inertia_zz", PR, "platform.inertia_zz_kg_m2", set_value("inertia_zz_kg_m2", "nan")),
    ("nan_inertia_matrix", IP, "platform.inertia_in_platform_kg_m2[1][1]",
     set_value("inertia_in_platform_kg_m2", "[[0.086667, 0.0, 0.0], [0.0, nan, 0.0], [0.0, 0.0, 0.12]]")),
    # tension limits
    ("tension_min_eq_max", SQ, "cables[1].tension_max_n", set_value("tension_max_n", "20.0", 1)),
    ("tension_min_gt_max", P2, "cables[0].tension_max_n", set_value("tension_min_n", "25.0")),
    ("tension_min_negative", SQ, "cables[0].tension_min_n", set_value("tension_min_n", "-1.0")),
    ("tension_max_zero", ST, "cables[0].tension_max_n", set_value("tension_max_n", "0.0")),
    ("tension_max_negative", P2, "cables[2].tension_max_n", set_value("tension_max_n", "-20.0", 2)),
    # geometry of the cables
    ("coincident_anchors", SQ, "cables[1].anchor_in_world_m", copy_value("anchor_in_world_m", 0, 1)),
    ("coincident_anchors_last", IP, "cables[7].anchor_in_world_m", copy_value("anchor_in_world_m", 2, 7)),
    ("nearly_coincident_anchors", SC, "cables[2].anchor_in_world_m", set_value("anchor_in_world_m", "[0.0, -2.0, 1e-12]", 2)),
    ("attachment_nonzero_point_mass", P2, "cables[1].attachment_in_platform_m", set_value("attachment_in_platform_m", "[0.01, 0.0]", 1)),
    # winch / cable parameters
    ("drum_radius_zero", P2, "cables[0].drum_radius_m", set_value("drum_radius_m", "0.0")),
    ("drum_radius_negative", IP, "cables[6].drum_radius_m", set_value("drum_radius_m", "-0.05", 6)),
    ("winch_inertia_zero", SQ, "cables[1].winch_inertia_kg_m2", set_value("winch_inertia_kg_m2", "0.0", 1)),
    ("winch_damping_negative", P2, "cables[0].winch_damping_nm_s_per_rad", set_value("winch_damping_nm_s_per_rad", "-0.005")),
    ("axial_stiffness_zero", ST, "cables[1].axial_stiffness_n", set_value("axial_stiffness_n", "0", 1)),
    ("axial_damping_negative", SQ, "cables[3].axial_damping_n_s", set_value("axial_damping_n_s", "-1.0", 3)),
    ("encoder_counts_zero", P2, "cables[0].encoder_counts_per_rev", set_value("encoder_counts_per_rev", "0")),
    ("encoder_counts_negative", SC, "cables[2].encoder_counts_per_rev", set_value("encoder_counts_per_rev", "-8192", 2)),
    ("encoder_counts_overflow_u32", P2, "cables[1].encoder_counts_per_rev", set_value("encoder_counts_per_rev", "4294967296", 1)),
    # array sizes
    ("anchor_3d_in_planar", SQ, "cables[0].anchor_in_world_m", set_value("anchor_in_world_m", "[-1.0, 1.0, 0.0]")),
    ("anchor_2d_in_spatial", SC, "cables[1].anchor_in_world_m", set_value("anchor_in_world_m", "[0.0, 0.0]", 1)),
    ("attachment_2d_in_spatial_rigid", IP, "cables[0].attachment_in_platform_m", set_value("attachment_in_platform_m", "[0.15, 0.15]")),
    ("gravity_2d_in_spatial", SC, "platform.gravity_in_world_m_s2", set_value("gravity_in_world_m_s2", "[0.0, -9.81]")),
    ("gravity_empty", P2, "platform.gravity_in_world_m_s2", set_value("gravity_in_world_m_s2", "[]")),
    ("home_pose_too_short", IP, "home_pose", set_value("home_pose", "[0.0, 0.0, 1.5]")),
    ("home_pose_too_long", P2, "home_pose", set_value("home_pose", "[0.65, 0.85, 0.0]")),
    ("box_min_wrong_length", SQ, "collision_box.min_corner_in_world_m", set_value("min_corner_in_world_m", "[-0.9]")),
    ("safe_point_wrong_length", SC, "safe_points[0].position_in_world_m", set_value("position_in_world_m", "[0.4, -0.4]")),
    ("inertia_two_rows", IP, "platform.inertia_in_platform_kg_m2",
     set_value("inertia_in_platform_kg_m2", "[[0.086667, 0.0, 0.0], [0.0, 0.086667, 0.0]]")),
    ("inertia_short_row", IP, "platform.inertia_in_platform_kg_m2[2]",
     set_value("inertia_in_platform_kg_m2", "[[0.086667, 0.0, 0.0], [0.0, 0.086667, 0.0], [0.0, 0.12]]")),
    # cable count
    ("too_few_cables_planar", P2, "cables", keep_cables(1)),
    ("too_few_cables_spatial_rigid", IP, "cables", keep_cables(5)),
    ("too_few_cables_spatial_point", SC, "cables", keep_cables(2)),
    ("too_many_cables", SQ, "cables", add_cables(13)),
    # platform mass and inertia
    ("mass_zero", P2, "platform.mass_kg", set_value("mass_kg", "0.0")),
    ("mass_negative", IP, "platform.mass_kg", set_value("mass_kg", "-8.0")),
    ("inertia_zz_zero", PR, "platform.inertia_zz_kg_m2", set_value("inertia_zz_kg_m2", "0.0")),
    ("inertia_zz_negative", PR, "platform.inertia_zz_kg_m2", set_value("inertia_zz_kg_m2", "-0.027083")),
    ("inertia_asymmetric", IP, "platform.inertia_in_platform_kg_m2",
     set_value("inertia_in_platform_kg_m2", "[[0.086667, 0.01, 0.0], [0.0, 0.086667, 0.0], [0.0, 0.0, 0.12]]")),
    ("inertia_indefinite", IP, "platform.inertia_in_platform_kg_m2",
     set_value("inertia_in_platform_kg_m2", "[[0.086667, 0.0, 0.0], [0.0, -0.086667, 0.0], [0.0, 0.0, 0.12]]")),
    ("inertia_singular", IP, "platform.inertia_in_platform_kg_m2",
     set_value("inertia_in_platform_kg_m2", "[[0.0, 0.0, 0.0], [0.0, 0.086667, 0.0], [0.0, 0.0, 0.12]]")),
    ("inertia_zero_matrix", IP, "platform.inertia_in_platform_kg_m2",
     set_value("inertia_in_platform_kg_m2", "[[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]")),
    # collision box, safe points, home pose
    ("box_min_eq_max", SQ, "collision_box.max_corner_in_world_m", set_value("max_corner_in_world_m", "[0.98, -0.98]")),
    ("box_min_gt_max", SC, "collision_box.max_corner_in_world_m", set_value("min_corner_in_world_m", "[0.0, -2.0, 0.5]")),
    ("box_inverted", P2, "collision_box.max_corner_in_world_m", set_value("max_corner_in_world_m", "[0.0, 0.0]")),
    ("safe_point_outside_box", P2, "safe_points[0].position_in_world_m", set_value("position_in_world_m", "[0.65, 1.5]")),
    ("safe_point_outside_box_second", IP, "safe_points[1].position_in_world_m", set_value("position_in_world_m", "[0.0, 0.0, 0.1]", 1)),
    ("home_pose_outside_box", SC, "home_pose", set_value("home_pose", "[1.0, -1.0, 0.5]")),
    ("duplicate_safe_point_name", PR, "safe_points[1].name", replace_text('name = "example_pose"', 'name = "centre"')),
    # motion type
    ("motion_unknown", P2, "motion", set_value("motion", '"planar_point"')),
    ("motion_wrong_case", SQ, "motion", set_value("motion", '"Planar_Point_Mass"')),
    ("motion_empty", SC, "motion", set_value("motion", '""')),
    ("motion_spatial_on_planar_file", P2, "platform.gravity_in_world_m_s2", set_value("motion", '"spatial_point_mass"')),
]


def main():
    for old in HERE.glob("*.toml"):
        old.unlink()
    seen = set()
    for stem, src, expect, edit in MUTATIONS:
        assert stem not in seen, stem
        seen.add(stem)
        lines = (ROBOTS / f"{src}.toml").read_text().split("\n")
        lines = edit(lines)
        body = "\n".join(lines)
        head = f"# expect: {expect}\n# mutation of configs/robots/{src}.toml: {stem.replace('_', ' ')}\n"
        (HERE / f"{stem}.toml").write_text(head + body)
    print(f"wrote {len(MUTATIONS)} mutations")


if __name__ == "__main__":
    main()
