<!-- DLR/HIT Hand II (right hand), a MuJoCo model built from published numbers.
     Every number's source and every simplification: README.md in this folder.
     Frames: the root body "hand_base" is the hand base frame of the ROS description
     (palm faces +x, fingers point +z, thumb on +y). Within a finger, x runs along the
     finger, z is the palmar side (positive flexion curls towards it), J0 turns about z
     and J1..J3 about -y. -->
<mujoco model="dlr_hit_2">
  <compiler angle="radian" autolimits="true"/>

  <default>
    <default class="dlr_hit_2">
      <joint armature="0.001" solreflimit="0.004 1" solimplimit="0.95 0.99 0.001"/>
      <geom rgba="0.75 0.75 0.78 1"/>
      <site group="4" rgba="0.9 0.2 0.2 1"/>

      <default class="visual">
        <geom type="box" contype="0" conaffinity="0" group="2" density="0"/>
        <default class="palm_visual">
          <geom size="0.016 0.05 0.05" pos="0 0 0.05" rgba="0.35 0.37 0.4 1"/>
        </default>
        <default class="base_cover_visual">
          <geom size="0.009 0.011 0.011" pos="-0.008 0 0" rgba="0.35 0.37 0.4 1"/>
        </default>
        <default class="proximal_visual">
          <geom size="0.0325 0.011 0.011" pos="0.0275 0 0"/>
        </default>
        <default class="medial_visual">
          <geom size="0.0125 0.0105 0.0105" pos="0.0125 0 0"/>
        </default>
        <default class="distal_visual">
          <geom type="capsule" size="0.0105" fromto="0 0 0 0.0165 0 0" rgba="0.85 0.85 0.88 1"/>
        </default>
      </default>

      <default class="collision">
        <geom group="3" contype="1" conaffinity="2" condim="4" friction="0.8 0.005 0.0001"
              solref="0.005 1" solimp="0.95 0.99 0.001" rgba="0.4 0.6 0.9 0.5"/>
        <default class="palm_collision">
          <geom type="box" size="0.015 0.048 0.05" pos="0 0 0.05"/>
        </default>
        <default class="thumb_mount_collision">
          <geom type="capsule" size="0.012" fromto="0.005 0.03 0.05 0.055 0.042 0.075"/>
        </default>
        <default class="base_cover_collision">
          <geom type="capsule" size="0.0105" fromto="-0.015 0 0 0 0 0"/>
        </default>
        <default class="proximal_collision">
          <geom type="capsule" size="0.0105" fromto="0 0 0 0.055 0 0"/>
        </default>
        <default class="medial_collision">
          <geom type="capsule" size="0.0105" fromto="0 0 0 0.025 0 0"/>
        </default>
        <default class="distal_collision">
          <geom type="capsule" size="0.0105" fromto="0 0 0 0.0165 0 0"/>
        </default>
      </default>

      <default class="pad">
        <site type="sphere" size="0.003"/>
      </default>
      <default class="tip">
        <site type="sphere" size="0.004" rgba="0.2 0.9 0.2 1"/>
      </default>
      <default class="palm_site">
        <site type="box" size="0.001 0.02 0.02" rgba="0.2 0.2 0.9 0.5"/>
      </default>

      <default class="j0">
        <joint axis="0 0 1" range="-0.2618 0.2618" damping="0.37"/>
        <position kp="5" inheritrange="1" forcerange="-1 1"/>
      </default>
      <default class="j1">
        <joint axis="0 -1 0" range="0 1.4835" damping="0.37"/>
        <position kp="5.75" inheritrange="1" forcerange="-1.15 1.15"/>
        <default class="thumb_j1">
          <joint range="-0.8 1.4835"/>
        </default>
      </default>
      <default class="j2">
        <joint axis="0 -1 0" range="0 1.1345" damping="0.1"/>
        <position kp="3" inheritrange="1" forcerange="-0.6 0.6"/>
      </default>
      <default class="j3">
        <joint axis="0 -1 0" range="0 1.1345" damping="0.1"/>
      </default>
      <default class="coupling">
        <equality solref="0.005 1" solimp="0.99 0.999 0.001"/>
      </default>
    </default>
  </default>

  <worldbody>
    <!-- Kinematic wrist target: move this body, the weld drags the hand along. -->
    <body name="wrist_mocap" mocap="true"/>
    <body name="hand_base" childclass="dlr_hit_2" gravcomp="1">
      <freejoint name="hand_root"/>
      <inertial pos="0.0112 0 0.0566" mass="1.1485" diaginertia="0.00184 0.00104 0.000968"/>
      <geom name="palm_collision" class="palm_collision"/>
      <geom name="thumb_mount_collision" class="thumb_mount_collision"/>
      <geom name="palm_visual" class="palm_visual"/>
      <geom name="thumb_mount_visual" class="visual" type="capsule" size="0.012"
            fromto="0.005 0.03 0.05 0.055 0.042 0.075" rgba="0.35 0.37 0.4 1"/>
      <!-- Palm frame: on the palm surface, z = approach axis (palm normal), x = towards the fingers. -->
      <site name="palm" class="palm_site" pos="0.015 0 0.06" xyaxes="0 0 1 0 -1 0"/>
      <!-- thumb: base pose from the ROS description, rpy 0.225810 -1.083656 0.411355 -->
      <body name="thumb_base" pos="0.06218 0.04437 0.07873" quat="0.821503 0.199145 -0.481905 0.230741" gravcomp="1">
        <geom name="thumb_base_cover_collision" class="base_cover_collision" mass="0.0176"/>
        <geom name="thumb_base_cover_visual" class="base_cover_visual"/>
        <body name="thumb_proximal" gravcomp="1">
          <joint name="thumb_j0" class="j0"/>
          <joint name="thumb_j1" class="thumb_j1"/>
          <geom name="thumb_proximal_collision" class="proximal_collision" mass="0.0232"/>
          <geom name="thumb_proximal_visual" class="proximal_visual"/>
          <site name="thumb_pad_proximal" class="pad" pos="0.0275 0 0.0105"/>
          <body name="thumb_medial" pos="0.055 0 0" gravcomp="1">
            <joint name="thumb_j2" class="j2"/>
            <geom name="thumb_medial_collision" class="medial_collision" mass="0.0158"/>
            <geom name="thumb_medial_visual" class="medial_visual"/>
            <site name="thumb_pad_medial" class="pad" pos="0.0125 0 0.0105"/>
            <body name="thumb_distal" pos="0.025 0 0" gravcomp="1">
              <joint name="thumb_j3" class="j3"/>
              <geom name="thumb_distal_collision" class="distal_collision" mass="0.0137"/>
              <geom name="thumb_distal_visual" class="distal_visual"/>
              <site name="thumb_pad_distal" class="pad" pos="0.0135 0 0.0105"/>
              <site name="thumb_tip" class="tip" pos="0.027 0 0"/>
            </body>
          </body>
        </body>
      </body>
      <!-- index: base pose from the ROS description, rpy 3.054326 -1.570796 0 -->
      <body name="index_base" pos="-0.00253 0.03680 0.10778" quat="0.030844 0.706434 -0.030844 0.706434" gravcomp="1">
        <geom name="index_base_cover_collision" class="base_cover_collision" mass="0.0176"/>
        <geom name="index_base_cover_visual" class="base_cover_visual"/>
        <body name="index_proximal" gravcomp="1">
          <joint name="index_j0" class="j0"/>
          <joint name="index_j1" class="j1"/>
          <geom name="index_proximal_collision" class="proximal_collision" mass="0.0232"/>
          <geom name="index_proximal_visual" class="proximal_visual"/>
          <site name="index_pad_proximal" class="pad" pos="0.0275 0 0.0105"/>
          <body name="index_medial" pos="0.055 0 0" gravcomp="1">
            <joint name="index_j2" class="j2"/>
            <geom name="index_medial_collision" class="medial_collision" mass="0.0158"/>
            <geom name="index_medial_visual" class="medial_visual"/>
            <site name="index_pad_medial" class="pad" pos="0.0125 0 0.0105"/>
            <body name="index_distal" pos="0.025 0 0" gravcomp="1">
              <joint name="index_j3" class="j3"/>
              <geom name="index_distal_collision" class="distal_collision" mass="0.0137"/>
              <geom name="index_distal_visual" class="distal_visual"/>
              <site name="index_pad_distal" class="pad" pos="0.0135 0 0.0105"/>
              <site name="index_tip" class="tip" pos="0.027 0 0"/>
            </body>
          </body>
        </body>
      </body>
      <!-- middle: base pose from the ROS description, rpy -3.141593 -1.570796 0 -->
      <body name="middle_base" pos="-0.00370 0.01000 0.11778" quat="0 -0.707107 0 -0.707107" gravcomp="1">
        <geom name="middle_base_cover_collision" class="base_cover_collision" mass="0.0176"/>
        <geom name="middle_base_cover_visual" class="base_cover_visual"/>
        <body name="middle_proximal" gravcomp="1">
          <joint name="middle_j0" class="j0"/>
          <joint name="middle_j1" class="j1"/>
          <geom name="middle_proximal_collision" class="proximal_collision" mass="0.0232"/>
          <geom name="middle_proximal_visual" class="proximal_visual"/>
          <site name="middle_pad_proximal" class="pad" pos="0.0275 0 0.0105"/>
          <body name="middle_medial" pos="0.055 0 0" gravcomp="1">
            <joint name="middle_j2" class="j2"/>
            <geom name="middle_medial_collision" class="medial_collision" mass="0.0158"/>
            <geom name="middle_medial_visual" class="medial_visual"/>
            <site name="middle_pad_medial" class="pad" pos="0.0125 0 0.0105"/>
            <body name="middle_distal" pos="0.025 0 0" gravcomp="1">
              <joint name="middle_j3" class="j3"/>
              <geom name="middle_distal_collision" class="distal_collision" mass="0.0137"/>
              <geom name="middle_distal_visual" class="distal_visual"/>
              <site name="middle_pad_distal" class="pad" pos="0.0135 0 0.0105"/>
              <site name="middle_tip" class="tip" pos="0.027 0 0"/>
            </body>
          </body>
        </body>
      </body>
      <!-- ring: base pose from the ROS description, rpy -3.054326 -1.570796 0 -->
      <body name="ring_base" pos="0.00000 -0.01680 0.11258" quat="0.030844 -0.706434 -0.030844 -0.706434" gravcomp="1">
        <geom name="ring_base_cover_collision" class="base_cover_collision" mass="0.0176"/>
        <geom name="ring_base_cover_visual" class="base_cover_visual"/>
        <body name="ring_proximal" gravcomp="1">
          <joint name="ring_j0" class="j0"/>
          <joint name="ring_j1" class="j1"/>
          <geom name="ring_proximal_collision" class="proximal_collision" mass="0.0232"/>
          <geom name="ring_proximal_visual" class="proximal_visual"/>
          <site name="ring_pad_proximal" class="pad" pos="0.0275 0 0.0105"/>
          <body name="ring_medial" pos="0.055 0 0" gravcomp="1">
            <joint name="ring_j2" class="j2"/>
            <geom name="ring_medial_collision" class="medial_collision" mass="0.0158"/>
            <geom name="ring_medial_visual" class="medial_visual"/>
            <site name="ring_pad_medial" class="pad" pos="0.0125 0 0.0105"/>
            <body name="ring_distal" pos="0.025 0 0" gravcomp="1">
              <joint name="ring_j3" class="j3"/>
              <geom name="ring_distal_collision" class="distal_collision" mass="0.0137"/>
              <geom name="ring_distal_visual" class="distal_visual"/>
              <site name="ring_pad_distal" class="pad" pos="0.0135 0 0.0105"/>
              <site name="ring_tip" class="tip" pos="0.027 0 0"/>
            </body>
          </body>
        </body>
      </body>
      <!-- little: base pose from the ROS description, rpy -2.967060 -1.570796 0 -->
      <body name="little_base" pos="0.00097 -0.04340 0.09358" quat="0.061628 -0.704416 -0.061628 -0.704416" gravcomp="1">
        <geom name="little_base_cover_collision" class="base_cover_collision" mass="0.0176"/>
        <geom name="little_base_cover_visual" class="base_cover_visual"/>
        <body name="little_proximal" gravcomp="1">
          <joint name="little_j0" class="j0"/>
          <joint name="little_j1" class="j1"/>
          <geom name="little_proximal_collision" class="proximal_collision" mass="0.0232"/>
          <geom name="little_proximal_visual" class="proximal_visual"/>
          <site name="little_pad_proximal" class="pad" pos="0.0275 0 0.0105"/>
          <body name="little_medial" pos="0.055 0 0" gravcomp="1">
            <joint name="little_j2" class="j2"/>
            <geom name="little_medial_collision" class="medial_collision" mass="0.0158"/>
            <geom name="little_medial_visual" class="medial_visual"/>
            <site name="little_pad_medial" class="pad" pos="0.0125 0 0.0105"/>
            <body name="little_distal" pos="0.025 0 0" gravcomp="1">
              <joint name="little_j3" class="j3"/>
              <geom name="little_distal_collision" class="distal_collision" mass="0.0137"/>
              <geom name="little_distal_visual" class="distal_visual"/>
              <site name="little_pad_distal" class="pad" pos="0.0135 0 0.0105"/>
              <site name="little_tip" class="tip" pos="0.027 0 0"/>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <equality>
    <!-- Anchored at the palm's centre of mass (in hand_base), not at the world origin. -->
    <weld name="wrist_weld" body1="wrist_mocap" body2="hand_base" anchor="0.0112 0 0.0566"
          solref="0.01 1"/>
    <!-- J3 = J2: the steel coupling of the real finger, rigid in MuJoCo's sense. -->
    <joint name="thumb_j3_follows_j2" class="coupling" joint1="thumb_j3" joint2="thumb_j2"/>
    <joint name="index_j3_follows_j2" class="coupling" joint1="index_j3" joint2="index_j2"/>
    <joint name="middle_j3_follows_j2" class="coupling" joint1="middle_j3" joint2="middle_j2"/>
    <joint name="ring_j3_follows_j2" class="coupling" joint1="ring_j3" joint2="ring_j2"/>
    <joint name="little_j3_follows_j2" class="coupling" joint1="little_j3" joint2="little_j2"/>
  </equality>

  <actuator>
    <position name="thumb_a0" class="j0" joint="thumb_j0"/>
    <position name="thumb_a1" class="j1" joint="thumb_j1"/>
    <position name="thumb_a2" class="j2" joint="thumb_j2"/>
    <position name="index_a0" class="j0" joint="index_j0"/>
    <position name="index_a1" class="j1" joint="index_j1"/>
    <position name="index_a2" class="j2" joint="index_j2"/>
    <position name="middle_a0" class="j0" joint="middle_j0"/>
    <position name="middle_a1" class="j1" joint="middle_j1"/>
    <position name="middle_a2" class="j2" joint="middle_j2"/>
    <position name="ring_a0" class="j0" joint="ring_j0"/>
    <position name="ring_a1" class="j1" joint="ring_j1"/>
    <position name="ring_a2" class="j2" joint="ring_j2"/>
    <position name="little_a0" class="j0" joint="little_j0"/>
    <position name="little_a1" class="j1" joint="little_j1"/>
    <position name="little_a2" class="j2" joint="little_j2"/>
  </actuator>
</mujoco>
