"""Quality indices of a grid (paper section 2.4): rod lengths, triangle and quad shape quality,
quad planarity, and the distance from nodes to the grid's own open boundary.

Gather-style kernels, one thread per rod / face / node, each writing only its own outputs. All
geometry is float64 (``wp.vec3d``): the tolerance shares of Tables 2 and 4 compare lengths to
1 cm on rods of a few metres, so float32 rounding (about 1e-7 relative) is close to mattering.
"""

import warp as wp

wp.set_module_options({"enable_backward": False})

# 4 sqrt(3), the normalisation that makes an equilateral triangle score exactly 1 (eq. 13).
FOUR_SQRT3 = wp.constant(wp.float64(6.928203230275509))


@wp.kernel
def rod_length_kernel(
    points: wp.array(dtype=wp.vec3d),
    rods: wp.array(dtype=wp.vec2i),
    # outputs
    lengths: wp.array(dtype=wp.float64),
):
    """Length [m] of each rod."""
    e = wp.tid()
    rod = rods[e]
    lengths[e] = wp.length(points[rod[1]] - points[rod[0]])


@wp.func
def triangle_quality(a: wp.vec3d, b: wp.vec3d, c: wp.vec3d) -> wp.vec2d:
    """(Qt, area [m^2]) of triangle abc: eq. 13, Qt = 4 sqrt(3) A / (l1^2 + l2^2 + l3^2).

    Qt is 1 for an equilateral triangle and 0 for a degenerate one (collinear or coincident nodes).
    """
    s = wp.float64(0.5) * wp.length(wp.cross(b - a, c - a))
    squares = wp.length_sq(b - a) + wp.length_sq(c - b) + wp.length_sq(a - c)
    q = wp.float64(0.0)
    # all three nodes coincident: no shape at all, score it as degenerate rather than divide by 0
    if squares > wp.float64(0.0):
        q = FOUR_SQRT3 * s / squares
    return wp.vec2d(q, s)


@wp.func
def corner_area(p: wp.vec3d, q: wp.vec3d, r: wp.vec3d, normal: wp.vec3d) -> wp.float64:
    """Area of triangle pqr, or 0 when it is folded against the quad's vector area ``normal``."""
    cr = wp.cross(q - p, r - p)
    s = wp.float64(0.0)
    if wp.dot(cr, normal) > wp.float64(0.0):
        s = wp.float64(0.5) * wp.length(cr)
    return s


@wp.func
def quad_quality(a: wp.vec3d, b: wp.vec3d, c: wp.vec3d, d: wp.vec3d) -> wp.vec2d:
    """(Qq, planarity) of quad ABCD (nodes in cyclic order): eq. 14 shape quality and the diagonal
    distance over the mean side.

    Qq = 4 * (S_ABC S_BCD / ((l_AB^2 + l_AD^2)(l_AB^2 + l_BC^2)))^(1/4)
           * (S_CDA S_ABD / ((l_BC^2 + l_CD^2)(l_CD^2 + l_AD^2)))^(1/4).
    Regrouped by corner it is the geometric mean of 4 S_corner / (l1^2 + l2^2) = 2 l1 l2 sin(theta)
    / (l1^2 + l2^2) over the four corners, each at most 1: so the paper's normalisation already
    gives exactly 1 for a square (2ab / (a^2 + b^2) for an a x b rectangle) and 0 for a degenerate
    quad. One addition to the paper: a corner triangle folded against the quad's vector area
    (a concave "dart" or a self-crossing "bow tie") counts as area 0, so folded quads score 0
    instead of looking good through unsigned areas; unfolded quads, planar or not, are unchanged.

    Planarity is the distance between the diagonal lines AC and BD divided by the mean side
    length: 0 for a planar quad (diagonals meet, or are parallel and so coplanar).
    """
    # twice the vector area of the quad; its direction is the quad's orientation
    normal = wp.cross(c - a, d - b)

    s_abc = corner_area(a, b, c, normal)
    s_bcd = corner_area(b, c, d, normal)
    s_cda = corner_area(c, d, a, normal)
    s_abd = corner_area(a, b, d, normal)

    ab2 = wp.length_sq(b - a)
    bc2 = wp.length_sq(c - b)
    cd2 = wp.length_sq(d - c)
    ad2 = wp.length_sq(d - a)
    den = (ab2 + ad2) * (ab2 + bc2) * (bc2 + cd2) * (cd2 + ad2)
    num = s_abc * s_bcd * s_cda * s_abd
    q = wp.float64(0.0)
    if den > wp.float64(0.0) and num > wp.float64(0.0):
        q = wp.float64(4.0) * wp.pow(num / den, wp.float64(0.25))

    mean_side = wp.float64(0.25) * (wp.sqrt(ab2) + wp.sqrt(bc2) + wp.sqrt(cd2) + wp.sqrt(ad2))
    normal_len = wp.length(normal)
    p = wp.float64(0.0)
    # parallel diagonals are coplanar: planarity 0, and the line distance formula would divide by 0
    if mean_side > wp.float64(0.0) and normal_len > wp.float64(1.0e-12) * mean_side * mean_side:
        p = wp.abs(wp.dot(normal, b - a)) / normal_len / mean_side
    return wp.vec2d(q, p)


@wp.kernel
def face_quality_kernel(
    points: wp.array(dtype=wp.vec3d),
    faces: wp.array2d(dtype=wp.int32),
    # outputs
    quality: wp.array(dtype=wp.float64),
    extra: wp.array(dtype=wp.float64),
):
    """Shape quality of each face and one more figure: (Qt, area [m^2]) of triangles (``faces``
    (F, 3)), (Qq, planarity) of quads (``faces`` (F, 4))."""
    f = wp.tid()
    a = points[faces[f, 0]]
    b = points[faces[f, 1]]
    c = points[faces[f, 2]]
    figures = wp.vec2d()
    if faces.shape[1] == 3:
        figures = triangle_quality(a, b, c)
    else:
        figures = quad_quality(a, b, c, points[faces[f, 3]])
    quality[f] = figures[0]
    extra[f] = figures[1]


@wp.func
def point_segment_distance(p: wp.vec3d, a: wp.vec3d, b: wp.vec3d) -> wp.float64:
    """Distance [m] from point p to segment ab."""
    ab = b - a
    ab2 = wp.length_sq(ab)
    t = wp.float64(0.0)
    if ab2 > wp.float64(0.0):
        t = wp.clamp(wp.dot(p - a, ab) / ab2, wp.float64(0.0), wp.float64(1.0))
    return wp.length(p - (a + t * ab))


@wp.kernel
def point_edge_distance_kernel(
    points: wp.array(dtype=wp.vec3d),
    edges: wp.array(dtype=wp.vec2i),
    edge_count: int,
    # outputs
    distance: wp.array(dtype=wp.float64),
):
    """Distance [m] from each point to the nearest of ``edges`` (segments between points).

    Brute force over all edges: it serves the grid's open boundary, a polyline of O(sqrt(N))
    edges, so N x E stays small and needs no acceleration structure. ``distance`` is 1e300 when
    ``edge_count`` is 0.
    """
    i = wp.tid()
    p = points[i]
    best = wp.float64(1.0e300)
    for k in range(edge_count):
        edge = edges[k]
        best = wp.min(best, point_segment_distance(p, points[edge[0]], points[edge[1]]))
    distance[i] = best
