"""Fixtures shared by the rendering, video and recording tests."""
import pytest

BOX_XML = """
<mujoco>
  <visual><global offwidth="320" offheight="240"/><headlight ambient=".4 .4 .4"/></visual>
  <worldbody>
    <light pos="0 0 3" dir="0 0 -1"/>
    <camera name="fixed" pos="0.2 -1.2 0.4" xyaxes="1 0 0 0 0.3 1"/>
    <geom name="floor" type="plane" size="3 3 .1" rgba=".2 .3 .4 1"/>
    <body name="box" pos="0 0 .2">
      <freejoint/>
      <geom name="box" type="box" size=".1 .1 .1" rgba="1 .2 .1 1"/>
      <body name="arm" pos=".1 0 0">
        <joint name="hinge" type="hinge" axis="0 1 0"/>
        <geom name="arm" type="capsule" fromto="0 0 0 .3 0 0" size=".03" rgba=".1 .8 .2 1"/>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


@pytest.fixture(scope="session")
def box_xml() -> str:
    """A small scene (floor, light, a fixed camera, a free box with a hinged arm) that renders fast."""
    return BOX_XML
