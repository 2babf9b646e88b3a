"""Message classes of the real PhaseSpace drivers, generated at run time with genpy (rospy's
own generator) from the vendors' field lists written out below, so the tests use neither the
adapter's vendored .msg files nor an installed package.

- `phasespace/Rigids` of PhaseSpace's example node (the OWL SDK's psnode, package `phasespace`):
  `Rigid[] rigids`, no header; published on `phasespace_rigids` in raw OWL millimetres, y up.
- `phasespace_msgs/Rigids` of the header-bearing drivers: a `std_msgs/Header` then
  `Rigid[] rigids`; published on `/phasespace/rigids`.

The md5 sums genpy computes must equal the ones the vendors' generated code carries
(`MD5` below; the adapter pins the same values in src/msg.rs).
"""
import genpy.dynamic

RIGID_FIELDS = """uint32 id
uint32 flags
uint64 time
float32 x
float32 y
float32 z
float32 qw
float32 qx
float32 qy
float32 qz
float32 cond
"""

HEADER_FIELDS = """uint32 seq
time stamp
string frame_id
"""

SEPARATOR = '\n' + '=' * 80 + '\n'

DEFINITIONS = {
    'phasespace/Rigids': 'Rigid[] rigids\n' + SEPARATOR + 'MSG: phasespace/Rigid\n' + RIGID_FIELDS,
    'phasespace_msgs/Rigids': (
        'std_msgs/Header header\nRigid[] rigids\n'
        + SEPARATOR + 'MSG: std_msgs/Header\n' + HEADER_FIELDS
        + SEPARATOR + 'MSG: phasespace_msgs/Rigid\n' + RIGID_FIELDS
    ),
}

MD5 = {
    'phasespace/Rigids': 'a8f3dae161da20e992e073ef65cea8a4',
    'phasespace_msgs/Rigids': '1db17ace582e60bc2646dffe29b31add',
    'phasespace/Rigid': '38b7ebb6b44ca41939e6c9ef2ebb6326',
}


def classes(type_name):
    """(Rigids, Rigid) classes of `type_name`; fails when genpy's md5 differs from the vendor's."""
    pkg = type_name.split('/')[0]
    generated = genpy.dynamic.generate_dynamic(type_name, DEFINITIONS[type_name])
    rigids, rigid = generated[type_name], generated[pkg + '/Rigid']
    if rigids._md5sum != MD5[type_name] or rigid._md5sum != MD5['phasespace/Rigid']:
        raise SystemExit(f'md5 mismatch for {type_name}: {rigids._md5sum} / {rigid._md5sum}')
    return rigids, rigid
