"""An independent BVH reader for the tests (not the project's C++ parser):
the hierarchy (joints, parents, offsets, channels), the frame time and the
frames, and forward kinematics to world joint positions with numpy."""
import numpy as np


class Bvh:
    def __init__(self):
        self.names, self.parents, self.offsets, self.channels = [], [], [], []
        self.frame_time = 0.0
        self.frames = None  # F x C


def read(path):
    tokens = open(path).read().split()
    b = Bvh()
    i, stack, last = 0, [], -1
    assert tokens[0] == "HIERARCHY", path
    i = 1
    while tokens[i] != "MOTION":
        t = tokens[i]
        if t in ("ROOT", "JOINT"):
            b.names.append(tokens[i + 1])
            b.parents.append(stack[-1] if stack else -1)
            b.offsets.append(None)
            b.channels.append([])
            last = len(b.names) - 1
            i += 2
        elif t == "End":  # End Site { OFFSET x y z }
            depth = 0
            i += 2
            while True:
                if tokens[i] == "{":
                    depth += 1
                elif tokens[i] == "}":
                    depth -= 1
                    if depth == 0:
                        break
                i += 1
            i += 1
            last = -1
        elif t == "{":
            stack.append(last)
            i += 1
        elif t == "}":
            stack.pop()
            i += 1
        elif t == "OFFSET":
            b.offsets[stack[-1]] = np.array([float(x) for x in tokens[i + 1:i + 4]])
            i += 4
        elif t == "CHANNELS":
            n = int(tokens[i + 1])
            b.channels[stack[-1]] = tokens[i + 2:i + 2 + n]
            i += 2 + n
        else:
            raise ValueError(f"{path}: unexpected token {t}")
    assert tokens[i + 1] == "Frames:"
    frames = int(tokens[i + 2])
    assert tokens[i + 3] == "Frame" and tokens[i + 4] == "Time:"
    b.frame_time = float(tokens[i + 5])
    values = np.array([float(x) for x in tokens[i + 6:]])
    width = sum(len(c) for c in b.channels)
    assert values.size == frames * width, (path, values.size, frames, width)
    b.frames = values.reshape(frames, width)
    return b


def axis_matrix(axis, degrees):
    a = np.radians(degrees)
    c, s = np.cos(a), np.sin(a)
    if axis == "X":
        return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    if axis == "Y":
        return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def positions(b):
    """F x J x 3 world positions: R = product of the rotation channels in
    file order (BVH's convention), translation = OFFSET with position channels
    in place."""
    F, J = b.frames.shape[0], len(b.names)
    out = np.zeros((F, J, 3))
    for f in range(F):
        row = b.frames[f]
        col = 0
        rot = [None] * J
        for j in range(J):
            t = b.offsets[j].copy()
            r = np.eye(3)
            for ch in b.channels[j]:
                v = row[col]
                col += 1
                if ch.endswith("position"):
                    t["XYZ".index(ch[0])] = v
                else:
                    r = r @ axis_matrix(ch[0], v)
            p = b.parents[j]
            if p < 0:
                rot[j], out[f, j] = r, t
            else:
                rot[j] = rot[p] @ r
                out[f, j] = out[f, p] + rot[p] @ t
    return out


def euler_from_matrix(r, order):
    """Angles (degrees) a0, a1, a2 with r = R_order[0](a0) R_order[1](a1) R_order[2](a2)
    for a Tait-Bryan order such as 'ZYX' (the middle angle in [-90, 90])."""
    i, j, k = ("XYZ".index(order[0]), "XYZ".index(order[1]), "XYZ".index(order[2]))
    # sign of the permutation (i, j, k): +1 for cyclic orders
    sign = 1.0 if (j - i) % 3 == 1 else -1.0
    a1 = np.arcsin(np.clip(sign * r[i, k], -1.0, 1.0))
    a0 = np.arctan2(-sign * r[j, k], r[k, k])
    a2 = np.arctan2(-sign * r[i, j], r[i, i])
    return np.degrees([a0, a1, a2])


def write(path, b):
    lines = ["HIERARCHY"]
    children = {j: [c for c in range(len(b.names)) if b.parents[c] == j] for j in range(len(b.names))}

    def joint(j, depth):
        ind = "\t" * depth
        lines.append(f"{ind}{'ROOT' if b.parents[j] < 0 else 'JOINT'} {b.names[j]}")
        lines.append(ind + "{")
        lines.append(f"{ind}\tOFFSET " + " ".join(repr(float(x)) for x in b.offsets[j]))
        lines.append(f"{ind}\tCHANNELS {len(b.channels[j])} " + " ".join(b.channels[j]))
        if not children[j]:
            lines.append(f"{ind}\tEnd Site\n{ind}\t{{\n{ind}\t\tOFFSET 0 0 0\n{ind}\t}}")
        for c in children[j]:
            joint(c, depth + 1)
        lines.append(ind + "}")

    joint(0, 0)
    lines.append("MOTION")
    lines.append(f"Frames: {b.frames.shape[0]}")
    lines.append(f"Frame Time: {b.frame_time!r}")
    for row in b.frames:
        lines.append(" ".join(repr(float(x)) for x in row))
    open(path, "w").write("\n".join(lines) + "\n")
