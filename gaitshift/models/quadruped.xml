<!--
  gaitshift embodied quadruped (a small dog-sized body, 10.6 kg). Issue 13 retuned the joints, the
  suspension and the feet with `gaitshift fit` (docs/embodied.md, section 12: what each value changed;
  12.8: the values packaged now, the best of a fit with the foot bars as a knob).

  Frame: x forward, y left, z up. Legs LF, RF, LH, RH (= legs 1..4 of spec section 1).
  Sizes and masses (SI units):
    trunk      two halves "fore" and "hind", each a 0.35 x 0.26 x 0.08 m box of 4.0 kg
    twist      hinge "twist" about +x between the halves, 0.13 m BELOW the trunk centre line
               (stiffness 150 N m/rad, damping 1 N m s/rad); q > 0 puts the LF and RH corners down.
               Below the trunk so the twist damping is the hinge's and not the feet slipping
               (embodied-notes section 2). Stiff: in diagonal support each half stands on one foot,
               and the old 10 N m/rad let the lifted corners fold down onto their feet (no trot foot
               left the ground below omega_m 1.25); 150-340 frees them. psi then has no lag of its
               own, so the controller low-passes it (trunk_filter roll+twist). 150, not the fit's 186
               (docs/embodied.md 12.17): with the trot's stride on, the softer hinge lets each half
               tip toward its own lifted corner, so a trot rolls the trunk half as much (the trot's
               roll read-out 1.3x the spring's, was 2.6x) and the trot returns from the bound where
               the reduced model's does (omega_m 1.6 going down, in nine of nine seeds; was 1.8 in seven).
    hips       at x = +-0.30 m, y = +-0.16 m from the trunk centre
    legs       0.25 m from hip to foot centre; 0.65 kg per leg (thigh 0.20 kg, shank + foot 0.45 kg)
    feet       a bar: a capsule r = 0.025 m lying along y (the hip axis, so the hip's swing does not
               tilt it), half-length 0.0185 m, 8.7 cm wide. A symmetric body's centre of mass lies on
               both diagonals of its four feet, so with point feet a lone lifted leg leaves it on
               the edge of the three-leg support and the trunk tips onto the lifted corner (measured
               with spheres at omega_m 0.8: median margin -0.2 cm when a fore leg lifts); the bar's
               width gives that support a static margin. Its half-length came from the fit (0.011-
               0.023 in the best ten); 4 cm resists the calibration's roll pattern (the roll gain
               doubles) and cost the pronk.
    hip        hinge about -y ("<leg>_hip", q > 0 swings the foot forward), position servo
               kp 166 N m/rad (fit), kv 4 N m s/rad, range +-0.6 rad
    lift       slide along +z ("<leg>_lift", q > 0 lifts the foot, q < 0 extends the leg in stance),
               position servo kp 1372 N/m (fit; 8000 lost the bound), kv 20 N s/m,
               range -0.06 .. 0.14 m (room for the stance push and the swing-clearance term)
    suspension fixed tendons couple the four lift joints in each trunk mode's pattern (an
               interconnected suspension) so each mode gets its own stiffness and damping:
               roll (+ - + -) k 75 N/m c 21.8 N s/m, pitch (+ + - -) k 720 N/m c 4.77 N s/m,
               twist (+ - - +) c 8 N s/m, heave (+ + + +) c 20 N s/m. Pitch is the stiffest (the
               reduced k_y = 16 is 4x k_x): a soft pitch let the bound decay into a pronk; 2000 N/m
               kept the CPG bound but resisted the lift command itself, so no fore foot lifted.
               The controller's lift feed-forward (lift_feedforward 0.014) cancels 1.4 % of the roll
               and pitch tendons' force on the commanded lifts. These values are the best of a fit
               around the bar feet, rounded (docs/embodied.md section 12.8).
               Per-leg dampers alone would give every mode zeta proportional to omega_n.
  Standing height: trunk centre 0.275 m with the feet just touching; it sags 1.6 cm under load
  (the home keyframe holds the pose settled under the lift kp of before section 12.7, 1794 N/m;
  with 1372 the body settles 3.5 mm lower within the start ramp, and every number since section
  12.7, the fit of section 12.8 included, was measured from this key).
  Contacts: robot geoms collide only with the floor (contype 2 / conaffinity 1).
  Look: the video shows drawn-only geoms (class "look": no mass, no contact): two ellipsoids over
               the trunk boxes (which are simulated but not drawn, group 3), a neck, a head, ears and
               a tail. They change no number: every array of a run is bit-identical with and without
               them (tested), and the recording's scene shows what the video shows.
-->
<mujoco model="gaitshift_quadruped">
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
    <material name="trunk" rgba=".75 .55 .3 1"/>
    <material name="leg" rgba=".3 .3 .35 1"/>
    <material name="foot" rgba=".1 .1 .1 1"/>
  </asset>

  <default>
    <default class="robot">
      <geom contype="2" conaffinity="1" friction="1.0 0.02 0.001" condim="3"/>
      <default class="trunk">
        <!-- group 3: simulated but not drawn; the "look" geoms below show the trunk -->
        <geom type="box" size=".175 .13 .04" mass="4.0" material="trunk" group="3"/>
      </default>
      <default class="look">
        <!-- drawn only: no mass, no contact, so the physics (and every number measured on it) is the
             boxes' and sticks'; they make the video read as an animal, not a table (issue 13) -->
        <geom contype="0" conaffinity="0" mass="0" group="1" material="trunk"/>
      </default>
      <default class="hip">
        <joint type="hinge" axis="0 -1 0" range="-0.6 0.6" damping="0.1" armature="0.01"/>
        <position kp="166" kv="4" ctrlrange="-0.6 0.6"/>
      </default>
      <default class="lift">
        <joint type="slide" axis="0 0 1" range="-0.06 0.14" damping="0" armature="0.01"/>
        <position kp="1372" kv="20" ctrlrange="-0.06 0.14"/>
      </default>
      <default class="thigh">
        <geom type="capsule" size=".02" fromto="0 0 0 0 0 -.10" mass="0.20" material="leg"/>
      </default>
      <default class="shank">
        <geom type="capsule" size=".015" fromto="0 0 -.06 0 0 -.25" mass="0.35" material="leg"/>
      </default>
      <default class="foot">
        <!-- a bar along y: the capsule's axis (its z) turned onto y, the quaternion written as
             MjSpec.to_xml writes it (6 digits), so a fit's rewritten bodies compile bit-identical feet -->
        <geom type="capsule" size=".025 .0185" pos="0 0 -.25" quat="0.707107 0.707107 0 0" mass="0.10" material="foot"/>
        <site type="capsule" size=".032 .0185" pos="0 0 -.25" quat="0.707107 0.707107 0 0" rgba="1 0 0 .2"/>
      </default>
    </default>
  </default>

  <worldbody>
    <light name="sun" pos="0 0 3" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="50 50 .1" material="grid" contype="1" conaffinity="1" friction="1.0 0.02 0.001"/>
    <camera name="side_fixed" pos="0 -2.5 0.6" xyaxes="1 0 0 0 .25 1"/>
    <camera name="overview_fixed" pos="-2.5 -2.5 1.8" xyaxes="1 -1 0 .4 .4 1"/>
    <body name="fore" pos=".175 0 .275" childclass="robot">
      <freejoint name="root"/>
      <camera name="track" mode="trackcom" pos="0 -1.6 .3" xyaxes="1 0 0 0 .2 1"/>
      <geom name="fore_trunk" class="trunk"/>
      <geom name="fore_look" class="look" type="ellipsoid" size=".2 .13 .065"/>
      <geom name="neck_look" class="look" type="capsule" size=".05" fromto=".12 0 .02 .25 0 .10"/>
      <geom name="head_look" class="look" type="ellipsoid" size=".075 .06 .06" pos=".28 0 .12"/>
      <geom name="snout_look" class="look" type="ellipsoid" size=".06 .035 .032" pos=".36 0 .10"/>
      <geom name="nose_look" class="look" type="sphere" size=".014" pos=".418 0 .108" material="foot"/>
      <geom name="ear_L_look" class="look" type="ellipsoid" size=".02 .012 .04" pos=".26 .04 .18" euler="-.3 0 0"/>
      <geom name="ear_R_look" class="look" type="ellipsoid" size=".02 .012 .04" pos=".26 -.04 .18" euler=".3 0 0"/>
      <site name="fore_imu" pos="0 0 0" size=".01"/>
      <body name="LF_thigh" pos=".125 .16 0">
        <joint name="LF_hip" class="hip"/>
        <geom name="LF_thigh" class="thigh"/>
        <body name="LF_shank">
          <joint name="LF_lift" class="lift"/>
          <geom name="LF_shank" class="shank"/>
          <geom name="LF_foot" class="foot"/>
          <site name="LF_foot" class="foot"/>
        </body>
      </body>
      <body name="RF_thigh" pos=".125 -.16 0">
        <joint name="RF_hip" class="hip"/>
        <geom name="RF_thigh" class="thigh"/>
        <body name="RF_shank">
          <joint name="RF_lift" class="lift"/>
          <geom name="RF_shank" class="shank"/>
          <geom name="RF_foot" class="foot"/>
          <site name="RF_foot" class="foot"/>
        </body>
      </body>
      <body name="hind" pos="-.35 0 0">
        <!-- the hinge sits at the junction of the halves (x = +0.175 in the hind frame), 0.13 m below -->
        <joint name="twist" type="hinge" axis="1 0 0" pos=".175 0 -.13" range="-0.5 0.5" stiffness="150" damping="1" armature="0.01"/>
        <geom name="hind_trunk" class="trunk"/>
        <geom name="hind_look" class="look" type="ellipsoid" size=".2 .125 .06"/>
        <geom name="tail_look" class="look" type="capsule" size=".015" fromto="-.17 0 .02 -.33 0 .13"/>
        <site name="hind_imu" pos="0 0 0" size=".01"/>
        <body name="LH_thigh" pos="-.125 .16 0">
          <joint name="LH_hip" class="hip"/>
          <geom name="LH_thigh" class="thigh"/>
          <body name="LH_shank">
            <joint name="LH_lift" class="lift"/>
            <geom name="LH_shank" class="shank"/>
            <geom name="LH_foot" class="foot"/>
            <site name="LH_foot" class="foot"/>
          </body>
        </body>
        <body name="RH_thigh" pos="-.125 -.16 0">
          <joint name="RH_hip" class="hip"/>
          <geom name="RH_thigh" class="thigh"/>
          <body name="RH_shank">
            <joint name="RH_lift" class="lift"/>
            <geom name="RH_shank" class="shank"/>
            <geom name="RH_foot" class="foot"/>
            <site name="RH_foot" class="foot"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <tendon>
    <!-- interconnected suspension: one tendon per trunk mode, length = sum(coef * lift) -->
    <fixed name="susp_roll" stiffness="75" damping="21.8" springlength="0">
      <joint joint="LF_lift" coef="1"/><joint joint="RF_lift" coef="-1"/>
      <joint joint="LH_lift" coef="1"/><joint joint="RH_lift" coef="-1"/>
    </fixed>
    <fixed name="susp_pitch" stiffness="720" damping="4.77" springlength="0">
      <joint joint="LF_lift" coef="1"/><joint joint="RF_lift" coef="1"/>
      <joint joint="LH_lift" coef="-1"/><joint joint="RH_lift" coef="-1"/>
    </fixed>
    <fixed name="susp_twist" damping="8">
      <joint joint="LF_lift" coef="1"/><joint joint="RF_lift" coef="-1"/>
      <joint joint="LH_lift" coef="-1"/><joint joint="RH_lift" coef="1"/>
    </fixed>
    <fixed name="susp_heave" damping="20">
      <joint joint="LF_lift" coef="1"/><joint joint="RF_lift" coef="1"/>
      <joint joint="LH_lift" coef="1"/><joint joint="RH_lift" coef="1"/>
    </fixed>
  </tendon>

  <actuator>
    <position name="LF_hip" joint="LF_hip" class="hip"/>
    <position name="RF_hip" joint="RF_hip" class="hip"/>
    <position name="LH_hip" joint="LH_hip" class="hip"/>
    <position name="RH_hip" joint="RH_hip" class="hip"/>
    <position name="LF_lift" joint="LF_lift" class="lift"/>
    <position name="RF_lift" joint="RF_lift" class="lift"/>
    <position name="LH_lift" joint="LH_lift" class="lift"/>
    <position name="RH_lift" joint="RH_lift" class="lift"/>
  </actuator>

  <sensor>
    <touch name="LF_touch" site="LF_foot"/>
    <touch name="RF_touch" site="RF_foot"/>
    <touch name="LH_touch" site="LH_foot"/>
    <touch name="RH_touch" site="RH_foot"/>
  </sensor>

  <keyframe>
    <!-- standing: trunk centre at the settled height, level, legs at their stance targets.
         qpos order: root (7), LF_hip LF_lift RF_hip RF_lift, twist, LH_hip LH_lift RH_hip RH_lift -->
    <key name="home" qpos=".175 0 .26222 1 0 0 0  0 .01203  0 .01203  0  0 .01203  0 .01203" ctrl="0 0 0 0 0 0 0 0"/>
  </keyframe>
</mujoco>
