<!--
  gaitshift embodied biped (8.4 kg): a pelvis and two stepping legs that sway laterally.

  Frame: x forward, y left, z up. Legs L, R (= legs 1, 2 of spec section 2).
  Sizes and masses (SI units):
    pelvis     0.14 x 0.28 x 0.10 m box, 6.0 kg
    hips       at y = +-0.10 m, 0.05 m below the pelvis centre
    hip roll   passive hinge about +x ("<leg>_roll"), stiffness 150 N m/rad, damping 10 N m s/rad:
               in single support the pelvis droops toward the lifted leg (the lateral sway that
               g_x reads); in double support the lift servos carry the roll.
    hip        fore-aft SLIDE along +x ("<leg>_hip", q > 0 moves the foot forward), servo with gear
               1/0.40 so its control is a leg angle in rad (q = 0.40 m * ctrl); effective
               stiffness on q: kp gear^2 = 3000 N/m, damping kv gear^2 = 100 N s/m.
               A slide rather than a pitch hinge: with a flat stance foot a hinge would pitch the
               pelvis instead of moving it forward; the slide keeps the pelvis level and the
               stance foot flat, so single support stays statically stable.
    lift       slide along +z ("<leg>_lift", q > 0 lifts the foot), servo kp 12000 N/m, kv 150 N s/m
               (stiff so a single stance leg sags < 1 cm and a 4 cm lift clears the floor)
    legs       0.40 m from hip to sole, 1.2 kg each (thigh 0.4, shank 0.5, foot 0.3)
    feet       large boxes ("snowshoes") 0.36 long x 0.30 wide x 0.024 m, centred 0.06 m inboard of
               the hip and 0.02 m forward, so one foot alone holds the centre of mass with a 9 cm
               margin inboard and 19 cm outboard (statically stable single support; no hidden
               supports). The two feet overlap in y and do not collide with each other (robot geoms
               touch only the floor). Narrower feet (0.17 m, 0.24 m) tipped over sideways within
               1-7 s of stepping; 0.22 m long feet let an in-phase start rock in pitch and fall
               (4-5 of 10 fresh seeds at omega_m 2-3, vs 0-1 with 0.36 m): docs/embodied.md.
-->
<mujoco model="gaitshift_biped">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" integrator="implicitfast"/>
  <visual>
    <global offwidth="1280" offheight="720"/>
  </visual>
  <asset>
    <!-- a sky gradient, so videos do not show a black void behind the body -->
    <texture name="sky" type="skybox" builtin="gradient" rgb1=".55 .7 .85" rgb2=".08 .1 .15" width="256" height="256"/>
    <texture name="grid" type="2d" builtin="checker" rgb1=".2 .3 .4" rgb2=".3 .4 .5" width="300" height="300"/>
    <material name="grid" texture="grid" texrepeat="8 8" reflectance=".1"/>
    <material name="pelvis" rgba=".4 .6 .75 1"/>
    <material name="leg" rgba=".3 .3 .35 1"/>
    <material name="foot" rgba=".1 .1 .1 1"/>
  </asset>

  <default>
    <default class="robot">
      <geom contype="2" conaffinity="1" friction="1.0 0.02 0.001" condim="3"/>
      <default class="roll">
        <joint type="hinge" axis="1 0 0" range="-0.4 0.4" stiffness="150" damping="10" armature="0.01"/>
      </default>
      <default class="hip">
        <joint type="slide" axis="1 0 0" range="-0.15 0.15" damping="0.5" armature="0.01"/>
        <position kp="480" kv="16" gear="2.5" ctrlrange="-0.35 0.35"/>
      </default>
      <default class="lift">
        <joint type="slide" axis="0 0 1" range="-0.02 0.10" armature="0.01"/>
        <position kp="12000" kv="150" ctrlrange="0 0.08"/>
      </default>
      <default class="thigh">
        <geom type="capsule" size=".025" fromto="0 0 0 0 0 -.15" mass="0.4" material="leg"/>
      </default>
      <default class="shank">
        <geom type="capsule" size=".02" fromto="0 0 -.10 0 0 -.376" mass="0.5" material="leg"/>
      </default>
      <default class="foot">
        <geom type="box" size=".18 .15 .012" mass="0.3" material="foot"/>
        <site type="box" size=".185 .155 .02" rgba="1 0 0 .2"/>
      </default>
    </default>
  </default>

  <worldbody>
    <light name="sun" pos="0 0 3" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="50 50 .1" material="grid" contype="1" conaffinity="1" friction="1.0 0.02 0.001"/>
    <camera name="side_fixed" pos="0 -2.5 0.6" xyaxes="1 0 0 0 .25 1"/>
    <camera name="front_fixed" pos="2.5 0 0.6" xyaxes="0 1 0 -.25 0 1"/>
    <body name="pelvis" pos="0 0 .45" childclass="robot">
      <freejoint name="root"/>
      <camera name="track" mode="trackcom" pos="0 -1.8 .2" xyaxes="1 0 0 0 .2 1"/>
      <geom name="pelvis" type="box" size=".07 .14 .05" mass="6.0" material="pelvis"/>
      <site name="pelvis_imu" pos="0 0 0" size=".01"/>
      <body name="L_thigh" pos="0 .10 -.05">
        <joint name="L_roll" class="roll"/>
        <joint name="L_hip" class="hip"/>
        <geom name="L_thigh" class="thigh"/>
        <body name="L_shank">
          <joint name="L_lift" class="lift"/>
          <geom name="L_shank" class="shank"/>
          <geom name="L_foot" class="foot" pos=".02 -.06 -.388"/>
          <site name="L_foot" class="foot" pos=".02 -.06 -.388"/>
        </body>
      </body>
      <body name="R_thigh" pos="0 -.10 -.05">
        <joint name="R_roll" class="roll"/>
        <joint name="R_hip" class="hip"/>
        <geom name="R_thigh" class="thigh"/>
        <body name="R_shank">
          <joint name="R_lift" class="lift"/>
          <geom name="R_shank" class="shank"/>
          <geom name="R_foot" class="foot" pos=".02 .06 -.388"/>
          <site name="R_foot" class="foot" pos=".02 .06 -.388"/>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <position name="L_hip" joint="L_hip" class="hip"/>
    <position name="R_hip" joint="R_hip" class="hip"/>
    <position name="L_lift" joint="L_lift" class="lift"/>
    <position name="R_lift" joint="R_lift" class="lift"/>
  </actuator>

  <sensor>
    <touch name="L_touch" site="L_foot"/>
    <touch name="R_touch" site="R_foot"/>
  </sensor>

  <keyframe>
    <!-- qpos order: root (7), L_roll L_hip L_lift, R_roll R_hip R_lift -->
    <key name="home" qpos="0 0 .4468 1 0 0 0  -.0007 0 .0028  .0007 0 .0028" ctrl="0 0 0 0"/>
  </keyframe>
</mujoco>
