#!/usr/bin/env bash
# Rebuilds the seed corpus fuzz/corpus/<target>/ from the shipped files (assets/, tests/scenes/)
# plus a few generated seeds (URDFs, STLs, verify_tiny byte strings), and the afl dictionaries
# fuzz/dict/<target>.dict (the keys, tags and keywords of each format, so that mutations
# splice in real field names). Idempotent: it replaces both. fuzz/regressions/ (the crashes
# found) is never touched.
#
#   bash fuzz/make-corpus.sh
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
C="$ROOT/fuzz/corpus"
rm -rf "$C"
mkdir -p "$C"/{scene,query,mjcf,urdf,mesh_obj,mesh_stl,verify_tiny}

# scene: every shipped scene.
cp "$ROOT"/assets/scenes/*.json "$C/scene/"
cp "$ROOT"/assets/mjcf/*.json "$C/scene/"
for f in "$ROOT"/tests/scenes/*.json; do
  cp "$f" "$C/scene/tests_$(basename "$f")"
done

# query: the example query files.
cp "$ROOT"/assets/queries/*.json "$C/query/"

# mjcf: the shipped worlds and their included parts (which are MJCF files too).
cp "$ROOT"/assets/mjcf/*.xml "$C/mjcf/"
for f in "$ROOT"/assets/mjcf/parts/*.xml; do
  cp "$f" "$C/mjcf/part_$(basename "$f")"
done

# mesh_obj: the shipped meshes (one mug wall is enough: the twelve differ only in numbers).
cp "$ROOT"/assets/meshes/plate.obj "$C/mesh_obj/"
cp "$ROOT"/assets/mjcf/meshes/mug_base.obj "$ROOT"/assets/mjcf/meshes/mug_handle.obj \
  "$ROOT"/assets/mjcf/meshes/mug_wall_00.obj "$C/mesh_obj/"

python3 - "$C" <<'PY'
import math, os, random, struct, sys
C = sys.argv[1]

def w(path, data):
    mode = "wb" if isinstance(data, bytes) else "w"
    with open(os.path.join(C, path), mode) as f:
        f.write(data)

# Cube as triangles (unit cube scaled 0.1).
V = [(x, y, z) for z in (0, .1) for y in (0, .1) for x in (0, .1)]
F = [(0, 2, 3), (0, 3, 1), (4, 5, 7), (4, 7, 6), (0, 1, 5), (0, 5, 4),
     (2, 6, 7), (2, 7, 3), (0, 4, 6), (0, 6, 2), (1, 3, 7), (1, 7, 5)]

obj = "".join(f"v {x} {y} {z}\n" for x, y, z in V) + "".join(
    f"f {a+1} {b+1} {c+1}\n" for a, b, c in F)
w("mesh_obj/cube.obj", obj)
# A quad-faced OBJ with normals and a group, and a prism.
w("mesh_obj/quads.obj", "o box\n" + "".join(f"v {x} {y} {z}\n" for x, y, z in V)
  + "vn 0 0 1\ng g1\nf 1//1 3//1 4//1 2//1\nf 5//1 6//1 8//1 7//1\nf 1 2 6 5\n"
    "f 3 7 8 4\nf 1 5 7 3\nf 2 4 8 6\n")
n, r, h = 8, 0.05, 0.02
pv = [(r*math.cos(2*math.pi*k/n), r*math.sin(2*math.pi*k/n), z) for z in (0, h) for k in range(n)]
pf = []
for k in range(n):
    k2 = (k + 1) % n
    pf += [(k, k2, n + k2), (k, n + k2, n + k)]
w("mesh_obj/prism.obj", "".join(f"v {x:.6f} {y:.6f} {z:.6f}\n" for x, y, z in pv)
  + "".join(f"f {a+1} {b+1} {c+1}\n" for a, b, c in pf))

def normal(a, b, c):
    u = [b[i]-a[i] for i in range(3)]; v = [c[i]-a[i] for i in range(3)]
    return (u[1]*v[2]-u[2]*v[1], u[2]*v[0]-u[0]*v[2], u[0]*v[1]-u[1]*v[0])

def stl_ascii(name, tris):
    s = f"solid {name}\n"
    for a, b, c in tris:
        nx, ny, nz = normal(a, b, c)
        s += f"facet normal {nx} {ny} {nz}\n outer loop\n"
        for p in (a, b, c):
            s += f"  vertex {p[0]} {p[1]} {p[2]}\n"
        s += " endloop\nendfacet\n"
    return s + f"endsolid {name}\n"

def stl_binary(tris):
    out = b"spots fuzz seed".ljust(80, b"\0") + struct.pack("<I", len(tris))
    for a, b, c in tris:
        out += struct.pack("<12fH", *normal(a, b, c), *a, *b, *c, 0)
    return out

cube = [(V[a], V[b], V[c]) for a, b, c in F]
tet = [((0, 0, 0), (0, 1, 0), (1, 0, 0)), ((0, 0, 0), (1, 0, 0), (0, 0, 1)),
       ((0, 0, 0), (0, 0, 1), (0, 1, 0)), ((1, 0, 0), (0, 1, 0), (0, 0, 1))]
w("mesh_stl/cube_ascii.stl", stl_ascii("cube", cube))
w("mesh_stl/tetra_ascii.stl", stl_ascii("t", tet))
w("mesh_stl/cube_binary.stl", stl_binary(cube))
w("mesh_stl/prism_binary.stl", stl_binary([(pv[a], pv[b], pv[c]) for a, b, c in pf]))

# urdf: primitives, a joint tree, meshes (package:// and relative, scaled), rpy origins.
w("urdf/box.urdf", '<robot name="cube"><link name="a"><collision><geometry>'
  '<box size="0.1 0.1 0.1"/></geometry></collision></link></robot>\n')
w("urdf/stand.urdf", """<?xml version="1.0"?>
<robot name="stand">
  <link name="base">
    <collision><origin xyz="0 0 0.01"/><geometry><box size="0.2 0.2 0.02"/></geometry></collision>
  </link>
  <link name="post">
    <collision><origin xyz="0 0 0.1"/><geometry><cylinder radius="0.01" length="0.2"/></geometry></collision>
  </link>
  <link name="knob">
    <collision><origin xyz="0 0 0" rpy="0.1 0.2 0.3"/><geometry><sphere radius="0.02"/></geometry></collision>
    <collision><geometry><capsule radius="0.01" length="0.05"/></geometry></collision>
  </link>
  <joint name="fix" type="fixed">
    <parent link="base"/><child link="post"/><origin xyz="0.05 0 0.02" rpy="0 0 0"/>
  </joint>
  <joint name="turn" type="revolute">
    <parent link="post"/><child link="knob"/><origin xyz="0 0 0.2" rpy="0 0 1.57"/>
    <axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/>
  </joint>
</robot>
""")
w("urdf/meshes.urdf", """<?xml version="1.0"?>
<robot name="meshy">
  <link name="a">
    <visual><geometry><box size="1 1 1"/></geometry></visual>
    <collision><geometry><mesh filename="package://meshy/meshes/cube.obj" scale="0.5 0.5 2"/></geometry></collision>
    <collision><origin xyz="0 0 0.1"/><geometry><mesh filename="cube.stl" scale="0.1 0.1 0.1"/></geometry></collision>
    <inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial>
  </link>
</robot>
""")
w("urdf/two_roots.urdf", '<robot name="r"><link name="a"><collision><geometry>'
  '<box size="0.1 0.1 0.1"/></geometry></collision></link><link name="b"><collision>'
  '<origin xyz="0.2 0 0"/><geometry><sphere radius="0.05"/></geometry></collision></link></robot>\n')

# verify_tiny: byte strings (the harness decodes them into a tiny scene): all zeros (the
# smallest values), "nice" middles, and a few seeded random strings.
w("verify_tiny/zeros", bytes(160))
w("verify_tiny/middle", bytes([100]) * 160)
w("verify_tiny/on_table", bytes([0]) + bytes([100]) * 159)
rng = random.Random(12)
for i in range(5):
    w(f"verify_tiny/random_{i}", bytes(rng.randrange(200) for _ in range(160)))
PY
# Dictionaries: JSON keys and tag values seen in the corpus plus the format's enum tags;
# XML element and attribute names; OBJ and STL keywords.
rm -rf "$ROOT/fuzz/dict"
mkdir -p "$ROOT/fuzz/dict"
python3 - "$C" "$ROOT/fuzz/dict" <<'PY'
import glob, json, os, re, sys
C, D = sys.argv[1], sys.argv[2]

def esc(t):
    return "".join(c if 32 <= ord(c) < 127 and c not in '"\\' else "\\x%02x" % ord(c) for c in t)

def write(name, tokens):
    with open(os.path.join(D, name + ".dict"), "w") as f:
        for i, t in enumerate(sorted(set(tokens))):
            f.write(f'k{i}="{esc(t)}"\n')

def keys(v, out):
    if isinstance(v, dict):
        for k, x in v.items():
            out.add(f'"{k}"')
            if isinstance(x, str) and len(x) < 24:
                out.add(f'"{x}"')
            keys(x, out)
    elif isinstance(v, list):
        for x in v:
            keys(x, out)

numbers = ["0", "-1", "1e-320", "1e39", "1e308", "-0.0", "4294967295", "18446744073709551616",
           "1e7", "[]", "{}", "null", "true", "false", "[[]]"]
scene_tags = ["box", "sphere", "cylinder", "capsule", "mesh", "compound", "urdf", "mjcf_body",
              "convex_hull", "decompose", "pose_drift", "spots_paper", "none", "spherical",
              "axial", "euler", "rk4", "implicit", "implicitfast", "pyramidal", "elliptic",
              "pgs", "cg", "newton"]
scene = set(f'"{t}"' for t in scene_tags) | set(numbers)
for f in glob.glob(os.path.join(C, "scene", "*.json")):
    keys(json.load(open(f)), scene)
for k in ["timestep", "sample_interval", "settle_time", "perturbation", "duration", "kicks",
          "linear", "angular", "rest_linear", "rest_angular", "rest_time", "criterion",
          "placement", "lift", "gap", "max_drop", "seed", "beta", "receptacle_radius",
          "kde_bandwidth", "samples", "modes", "confirmations", "mujoco", "integrator", "cone",
          "solver", "iterations", "ls_iterations", "tolerance", "impratio",
          "noslip_iterations", "multiccd", "contact_time_constant", "grid", "min", "max",
          "spacing", "on", "yaw_deg", "points", "symmetry", "axis", "regions", "keyframe",
          "mjcf", "body", "resolution", "concavity", "max_parts", "method", "collision",
          "scale", "quaternion", "rpy_deg", "restitution", "friction", "density", "mass"]:
    scene.add(f'"{k}"')
write("scene", scene)

query = set(numbers)
for f in glob.glob(os.path.join(C, "query", "*.json")):
    keys(json.load(open(f)), query)
write("query", query)

def xml_tokens(pattern):
    out = set()
    for f in glob.glob(pattern):
        text = open(f).read()
        out |= set("<" + m for m in re.findall(r"<([A-Za-z_]+)", text))
        out |= set(m + '="' for m in re.findall(r'([A-Za-z_]+)="', text))
        out |= set('"' + m + '"' for m in re.findall(r'="([^"]{1,16})"', text))
    return out

mj = xml_tokens(os.path.join(C, "mjcf", "*.xml")) | {
    "<include", "<default", "<worldbody", "<body", "<geom", "<joint", "<freejoint", "<site",
    "<asset", "<mesh", "<hfield", "<keyframe", "<key", "<equality", "<weld", "<tendon",
    "<actuator", "<compiler", "<option", "<frame", "<replicate", "<composite", "<flexcomp",
    "<attach", "<model", "qpos=\"", "type=\"", "size=\"", "fromto=\"", "meshdir=\"",
    "file=\"", "class=\"", "childclass=\"", "contype=\"", "conaffinity=\"",
    "\"plane\"", "\"ellipsoid\"", "\"hfield\"", "\"sdf\"", "\"box\"", "\"mesh\"",
    "\"capsule\"", "\"cylinder\"", "\"sphere\"", "\"free\"", "\"ball\"",
    "\"slide\"", "\"hinge\"", "/>", "</", "<!--", "-->", "<![CDATA[", "&amp;"}
write("mjcf", mj)

ur = xml_tokens(os.path.join(C, "urdf", "*.urdf")) | {
    "<robot", "<link", "<joint", "<collision", "<visual", "<inertial", "<geometry", "<origin",
    "<box", "<cylinder", "<capsule", "<sphere", "<mesh", "<parent", "<child", "<axis",
    "<limit", "<material", "filename=\"", "package://", "xyz=\"", "rpy=\"", "scale=\"",
    "\"fixed\"", "\"revolute\"", "\"continuous\"", "\"prismatic\"", "\"floating\"",
    "\"planar\"", "/>", "</", "<!--", "-->", " nan", " inf", " 1e39", " -1"}
write("urdf", ur)

write("mesh_obj", ["v ", "vn ", "vt ", "vp ", "f ", "l ", "p ", "o ", "g ", "s off", "s 1",
                   "usemtl ", "mtllib ", "/", "//", "\n", "\\\n", "#", " -1", " 1e39",
                   " nan", " inf", " 0"])
write("mesh_stl", ["solid ", "endsolid", "facet normal ", "endfacet", "outer loop", "endloop",
                   "vertex ", "\n", " nan", " 1e39", " -1", "\xff\xff\xff\xff",
                   "\x01\x00\x00\x00", "\x00\x00\x80\x7f"])
PY

echo "make-corpus: $(find "$C" -type f | wc -l) seeds, $(du -sh "$C" | cut -f1); dictionaries in fuzz/dict/"
