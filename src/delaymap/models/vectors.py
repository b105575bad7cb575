"""Three-vector arithmetic in component form (:mod:`delaymap.models.base`): the cross and dot
products the models' right-hand sides, tangent maps and geometries are written with."""


def cross(a, b):
    """a x b of two 3-tuples."""
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def dot(a, b):
    """a . b of two 3-tuples."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
