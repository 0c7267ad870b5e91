"""Named limits, in one place: what rotflow refuses to read, compute or write, and why.

Beside :mod:`rotflow.tolerances` (numbers that decide a branch of the method), these are the sizes
that keep a run bounded (docs/safety.md says what each promises). Imports nothing of rotflow.

========================== =============== ===========================================================
name                       value           why
========================== =============== ===========================================================
MAX_VERTICES               10,000,000      default vertex cap (``--max-vertices``, :data:`VERTICES_ENV`)
FACES_PER_VERTEX, _SLACK   4, 1024         faces (cells, records) allowed: 4 x cap + 1024 (closed
                                           triangle meshes have ~2 a vertex; tiny caps hold small meshes)
VALUES_PER_VERTEX, _SLACK  16, 4096        values in one array: 16 x cap + 4096 (a 3 x 3 frame is 9)
GIFTI_BYTES_PER_VERTEX     200             GIfTI XML a vertex may take (ASCII vertices and faces take
GIFTI_BYTES_SLACK          64 MB           less), plus 64 MB
GIFTI_GZIP_RATIO           64              a ``.gii.gz`` expands at most 64 times (numbers compress
                                           3 to 6 times, base64 barely)
DEFLATE_RATIO              1032            deflate (gzip, zlib) expands at most this many times
LZ4_RATIO, LZMA_RATIO      256, 10,000     the same for VTK's LZ4 and LZMA compressors (LZMA of zeros)
HEADER_BYTES               64 kB           a PLY, OFF or FreeSurfer header longer than this is refused
MAX_STEPS                  100,000         times one run may ask for
MAX_PICTURE_VALUES         10^8            coordinates over all frames of a picture, animation or page
MAX_ANIMATION_FRAMES       5,000           frames of an animation (about 0.1 s each)
MAX_MARKED_VERTICES        50,000          the viewer marks collisions up to this size (the exact search
                                           took minutes at 163,842 vertices)
COORD_MAX                  1e12            larger coordinates are refused: float64 keeps < 4 decimals
                                           and squared distances overflow the covariances
MAX_MANIFEST_BYTES         64 MB           a batch manifest (about 300,000 rows)
MAX_THREADS                1024            ``--threads``
SNIFF_MAX_BYTES            64 MB           a larger ``.vtk`` is never sniffed as an s-rep
INDEX_MAX_BYTES            16 MB           a larger ``.pvd``/``.series`` is never read as rotflow's index
========================== =============== ===========================================================

>>> MAX_VERTICES, FACES_PER_VERTEX * MAX_VERTICES + FACES_SLACK
(10000000, 40001024)
"""

__all__ = [
    "MAX_VERTICES", "VERTICES_ENV", "FACES_PER_VERTEX", "FACES_SLACK", "VALUES_PER_VERTEX", "VALUES_SLACK",
    "GIFTI_BYTES_PER_VERTEX", "GIFTI_BYTES_SLACK", "GIFTI_GZIP_RATIO", "DEFLATE_RATIO", "LZ4_RATIO", "LZMA_RATIO",
    "HEADER_BYTES", "MAX_STEPS", "MAX_PICTURE_VALUES", "MAX_ANIMATION_FRAMES", "MAX_MARKED_VERTICES", "COORD_MAX",
    "MAX_MANIFEST_BYTES", "MAX_THREADS", "SNIFF_MAX_BYTES", "INDEX_MAX_BYTES",
]

MAX_VERTICES = 10_000_000
VERTICES_ENV = "ROTFLOW_MAX_VERTICES"
FACES_PER_VERTEX, FACES_SLACK = 4, 1024
VALUES_PER_VERTEX, VALUES_SLACK = 16, 4096
GIFTI_BYTES_PER_VERTEX, GIFTI_BYTES_SLACK = 200, 64 << 20
GIFTI_GZIP_RATIO = 64
DEFLATE_RATIO = 1032
LZ4_RATIO, LZMA_RATIO = 256, 10_000
HEADER_BYTES = 1 << 16
MAX_STEPS = 100_000
MAX_PICTURE_VALUES = 100_000_000
MAX_ANIMATION_FRAMES = 5_000
MAX_MARKED_VERTICES = 50_000
COORD_MAX = 1e12
MAX_MANIFEST_BYTES = 64 << 20
MAX_THREADS = 1024
SNIFF_MAX_BYTES = 64 << 20
INDEX_MAX_BYTES = 16 << 20
