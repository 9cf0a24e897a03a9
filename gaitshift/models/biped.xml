<!--
  gaitshift embodied biped (8.7 kg): a pelvis on a soft roll spring over a hip bar, two stepping
  legs that sway laterally, and feet no wider than the hip spacing (issue 11).

  Frame: x forward, y left, z up. Legs L, R (= legs 1, 2 of spec section 2).
  Sizes and masses (SI units); every number is explained in docs/embodied.md, section 1 (biped):
    pelvis     0.14 x 0.28 x 0.10 m box, 6.0 kg, the root body (free joint). Roll inertia about its
               own centre of mass I = 6 (0.28^2 + 0.10^2) / 12 = 0.0442 kg m^2.
    pelvis_roll  the ONE roll hinge between the pelvis and the hip bar, about +x, placed at the
               pelvis's own centre of mass (so gravity and lateral accelerations put no torque on
               it), sized from I to the reduced spring of Eq. (5) in mapped time (sigma = 4 1/s):
               sqrt(k_x) = 2 model units -> omega_n = 2 sigma = 8 rad/s,
               stiffness k = (2 sigma)^2 I = 2.829 N m/rad, zeta = gamma_x / (2 sqrt(k_x)) = 0.25 ->
               damping c = 2 * 0.25 * (2 sigma) * I = 0.1768 N m s/rad; armature 0 (it would add to I).
               The pelvis's world roll, which g_x reads, is then the hip bar's tilt seen through a
               second-order spring with the reduced k_x and gamma_x (embodied-notes section 7).
               Measured: omega_n / sigma 1.99, zeta 0.24 (`gaitshift modes biped`).
    hip bar    0.3 kg capsule under the pelvis carrying both hips (hips at y = +-0.15 m, 0.05 m below
               the pelvis centre): light, so the pelvis's roll inertia dominates the mode.
    leg roll   passive hinge about +x at each hip ("<leg>_roll"), stiffness 400 N m/rad, damping 10:
               in single support the hip bar droops toward the lifted leg (the load shift g_x
               reads). 400 rather than the earlier 150: with 150 the droop (~3 cm) ate the 4 cm
               lift and the feet never left the ground in the walk (contact duty 0.94-1.0).
    hip        fore-aft SLIDE along +x ("<leg>_hip", q > 0 moves the foot forward), servo with gear
               1/0.40 so its control is a leg angle in rad (q = 0.40 m * ctrl); effective
               stiffness kp gear^2 = 3000 N/m, damping kv gear^2 = 100 N s/m. A slide rather than a
               pitch hinge: a hinge pitched the pelvis instead of moving it forward.
    lift       slide along +z ("<leg>_lift", q > 0 lifts the foot), servo kp 12000 N/m, kv 150 N s/m
               (stiff so a single stance leg sags < 1 cm and a 4 cm lift clears the floor)
    ankle      "<leg>_ankle": a passive ROCKER about +y, stiffness 200 N m/rad, damping 20 N m s/rad,
               whose axis lies 0.376 m below the foot centre: the foot rides on a circular arc of
               radius 0.376 m under the shank, so a fore-aft shift of the foot against the leg
               (1410 N/m, 141 N s/m along the arc) comes with a small pitch of the foot (1 cm ->
               0.027 rad). It damps the heel-toe rocking that the fore-aft hip strokes excite on a
               leg chain with no pitch joint. Tried and failed (falls in fresh 30 s starts at omega_m
               1.2-3.6, 5 seeds each, hop-gated hip with a 3r forward rate): rigid ankle 12 of 25, a
               hinge at the sole with the same k and c 20 of 35, a pure fore-aft shear slide
               (1414 N/m, 141 N s/m) 8 of 35; this rocker 0 of 90 (and 0 of 540 fresh starts with
               the final controller).
    legs       0.40 m from hip to sole, 1.2 kg each (thigh 0.4, shank 0.5, foot 0.3)
    feet       boxes 0.20 long x 0.30 wide x 0.024 m, centred under the hip (y = +-0.15) and 0.02 m
               forward: no longer than half the leg (0.20 m) and no wider than the hip spacing
               (0.30 m); the two inner edges meet at y = 0, so the feet never overlap. The CoM sits
               over the inner edge of a single stance foot: single support is not statically stable,
               the lifted foot catches the lateral tip. No hidden supports. 0.20 m wide feet tipped
               over sideways at omega_m 1.6-2.6 (embodied-notes section 7).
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
        <joint type="hinge" axis="1 0 0" range="-0.4 0.4" stiffness="400" damping="10" armature="0.01"/>
      </default>
      <default class="hip">
        <joint type="slide" axis="1 0 0" range="-0.15 0.15" damping="0.5" armature="0.01"/>
        <position kp="480" kv="16" gear="2.5" ctrlrange="-0.35 0.35"/>
      </default>
      <default class="lift">
        <joint type="slide" axis="0 0 1" range="-0.02 0.10" armature="0.01"/>
        <position kp="12000" kv="150" ctrlrange="0 0.08"/>
      </default>
      <default class="ankle">
        <joint type="hinge" axis="0 1 0" pos="0 0 -.376" stiffness="200" damping="20" range="-0.5 0.5" armature="0.001"/>
      </default>
      <default class="thigh">
        <geom type="capsule" size=".025" fromto="0 0 0 0 0 -.15" mass="0.4" material="leg"/>
      </default>
      <default class="shank">
        <geom type="capsule" size=".02" fromto="0 0 -.10 0 0 -.376" mass="0.5" material="leg"/>
      </default>
      <default class="foot">
        <geom type="box" size=".10 .15 .012" mass="0.3" material="foot"/>
        <site type="box" size=".105 .155 .02" rgba="1 0 0 .2"/>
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
      <body name="hipbar" pos="0 0 0">
        <!-- k = (2 sigma)^2 I, c = 2 * 0.25 * (2 sigma) I with sigma 4, I 0.0442 (see the header) -->
        <joint name="pelvis_roll" type="hinge" axis="1 0 0" pos="0 0 0" range="-0.5 0.5" stiffness="2.8288" damping="0.1768" armature="0"/>
        <geom name="hipbar" type="capsule" size=".02" fromto="0 .15 -.05 0 -.15 -.05" mass="0.3" material="leg"/>
        <body name="L_thigh" pos="0 .15 -.05">
          <joint name="L_roll" class="roll"/>
          <joint name="L_hip" class="hip"/>
          <geom name="L_thigh" class="thigh"/>
          <body name="L_shank">
            <joint name="L_lift" class="lift"/>
            <geom name="L_shank" class="shank"/>
            <body name="L_foot" pos=".02 0 -.388">
              <joint name="L_ankle" class="ankle"/>
              <geom name="L_foot" class="foot"/>
              <site name="L_foot" class="foot"/>
            </body>
          </body>
        </body>
        <body name="R_thigh" pos="0 -.15 -.05">
          <joint name="R_roll" class="roll"/>
          <joint name="R_hip" class="hip"/>
          <geom name="R_thigh" class="thigh"/>
          <body name="R_shank">
            <joint name="R_lift" class="lift"/>
            <geom name="R_shank" class="shank"/>
            <body name="R_foot" pos=".02 0 -.388">
              <joint name="R_ankle" class="ankle"/>
              <geom name="R_foot" class="foot"/>
              <site name="R_foot" class="foot"/>
            </body>
          </body>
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
    <!-- settled standing pose; qpos order: root (7), pelvis_roll, L_roll L_hip L_lift L_ankle,
         R_roll R_hip R_lift R_ankle -->
    <key name="home" qpos="0 0 .4464 1 0 0 0  0  0 0 .0029 .0048  0 0 .0029 .0048" ctrl="0 0 0 0"/>
  </keyframe>
</mujoco>
