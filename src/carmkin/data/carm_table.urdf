<?xml version="1.0"?>
<!-- carmkin robot description: GE OEC 3D C-arm with lateral rail on a STERIS CMAX table.
     Two branches of one tree rooted at "base". Every moving joint moves along or about z of its child frame.
     Collision shapes are primitives (boxes and cylinders, full sizes) in each link frame; a configuration
     collides when any CArm_* link touches any Table_* link. Limits in SI units (m, rad). -->
<robot name="carm_table">
  <link name="base"/>
  <link name="CArm_Base">
    <collision>
      <origin xyz="0 0 0.125" rpy="0 0 0"/>
      <geometry><box size="2 0.5 0.25"/></geometry>
    </collision>
  </link>
  <link name="CArm_Lateral">
    <collision>
      <origin xyz="-0.445 0 0" rpy="0 0 0"/>
      <geometry><box size="0.89 0.5 0.5"/></geometry>
    </collision>
  </link>
  <link name="CArm_Vertical">
    <collision>
      <origin xyz="0 0 -0.18" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.56"/></geometry>
    </collision>
  </link>
  <link name="CArm_WigWag">
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.5 0.3 0.2"/></geometry>
    </collision>
  </link>
  <link name="CArm_Horizontal">
    <collision>
      <origin xyz="0 0 0.25" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.5"/></geometry>
    </collision>
  </link>
  <link name="CArm_Tilt">
    <collision>
      <origin xyz="0 0 0.075" rpy="0 0 0"/>
      <geometry><box size="0.15 0.3 0.15"/></geometry>
    </collision>
  </link>
  <link name="CArm_Orbital"/>
  <link name="CArm_EndEffector">
    <collision name="c_segment_00">
      <origin xyz="-0.793668316 0.0694369802 0" rpy="0 0 4.6251225178"/>
      <geometry><box size="0.1482 0.1 0.2"/></geometry>
    </collision>
    <collision name="c_segment_01">
      <origin xyz="-0.793668316 -0.0694369802 0" rpy="0 0 4.799655443"/>
      <geometry><box size="0.1482 0.1 0.2"/></geometry>
    </collision>
    <collision name="c_segment_02">
      <origin xyz="-0.7695531058 -0.2062011332 0" rpy="0 0 4.9741883682"/>
      <geometry><box size="0.1482 0.1 0.2"/></geometry>
    </collision>
    <collision name="c_segment_03">
      <origin xyz="-0.7220554139 -0.3366999691 0" rpy="0 0 5.1487212934"/>
      <geometry><box size="0.1482 0.1 0.2"/></geometry>
    </collision>
    <collision name="c_segment_04">
      <origin xyz="-0.6526184337 -0.4569683468 0" rpy="0 0 5.3232542186"/>
      <geometry><box size="0.1482 0.1 0.2"/></geometry>
    </collision>
    <collision name="c_segment_05">
      <origin xyz="-0.5633519726 -0.5633519726 0" rpy="0 0 5.4977871438"/>
      <geometry><box size="0.1482 0.1 0.2"/></geometry>
    </collision>
    <collision name="c_segment_06">
      <origin xyz="-0.4569683468 -0.6526184337 0" rpy="0 0 5.672320069"/>
      <geometry><box size="0.1482 0.1 0.2"/></geometry>
    </collision>
    <collision name="c_segment_07">
      <origin xyz="-0.3366999691 -0.7220554139 0" rpy="0 0 5.8468529942"/>
      <geometry><box size="0.1482 0.1 0.2"/></geometry>
    </collision>
    <collision name="c_segment_08">
      <origin xyz="-0.2062011332 -0.7695531058 0" rpy="0 0 6.0213859194"/>
      <geometry><box size="0.1482 0.1 0.2"/></geometry>
    </collision>
    <collision name="c_segment_09">
      <origin xyz="-0.0694369802 -0.793668316 0" rpy="0 0 6.1959188446"/>
      <geometry><box size="0.1482 0.1 0.2"/></geometry>
    </collision>
    <collision name="c_segment_10">
      <origin xyz="0.0694369802 -0.793668316 0" rpy="0 0 6.3704517698"/>
      <geometry><box size="0.1482 0.1 0.2"/></geometry>
    </collision>
    <collision name="c_segment_11">
      <origin xyz="0.2062011332 -0.7695531058 0" rpy="0 0 6.544984695"/>
      <geometry><box size="0.1482 0.1 0.2"/></geometry>
    </collision>
    <collision name="c_segment_12">
      <origin xyz="0.3366999691 -0.7220554139 0" rpy="0 0 6.7195176202"/>
      <geometry><box size="0.1482 0.1 0.2"/></geometry>
    </collision>
    <collision name="c_segment_13">
      <origin xyz="0.4569683468 -0.6526184337 0" rpy="0 0 6.8940505454"/>
      <geometry><box size="0.1482 0.1 0.2"/></geometry>
    </collision>
    <collision name="c_segment_14">
      <origin xyz="0.5633519726 -0.5633519726 0" rpy="0 0 7.0685834706"/>
      <geometry><box size="0.1482 0.1 0.2"/></geometry>
    </collision>
    <collision name="c_segment_15">
      <origin xyz="0.6526184337 -0.4569683468 0" rpy="0 0 7.2431163958"/>
      <geometry><box size="0.1482 0.1 0.2"/></geometry>
    </collision>
    <collision name="c_segment_16">
      <origin xyz="0.7220554139 -0.3366999691 0" rpy="0 0 7.417649321"/>
      <geometry><box size="0.1482 0.1 0.2"/></geometry>
    </collision>
    <collision name="c_segment_17">
      <origin xyz="0.7695531058 -0.2062011332 0" rpy="0 0 7.5921822462"/>
      <geometry><box size="0.1482 0.1 0.2"/></geometry>
    </collision>
    <collision name="c_segment_18">
      <origin xyz="0.793668316 -0.0694369802 0" rpy="0 0 7.7667151714"/>
      <geometry><box size="0.1482 0.1 0.2"/></geometry>
    </collision>
    <collision name="c_segment_19">
      <origin xyz="0.793668316 0.0694369802 0" rpy="0 0 7.9412480966"/>
      <geometry><box size="0.1482 0.1 0.2"/></geometry>
    </collision>
    <collision name="source_arm">
      <origin xyz="0.625 0 0" rpy="0 0 0"/>
      <geometry><box size="0.25 0.2 0.2"/></geometry>
    </collision>
    <collision name="source_housing">
      <origin xyz="0.4625 0 0" rpy="0 0 0"/>
      <geometry><box size="0.075 0.3 0.3"/></geometry>
    </collision>
    <collision name="detector">
      <origin xyz="-0.5875 0 0" rpy="0 1.5707963268 0"/>
      <geometry><cylinder radius="0.1" length="0.325"/></geometry>
    </collision>
  </link>
  <link name="Table_Base">
    <collision name="wheel_base">
      <origin xyz="-0.15 0 0.05" rpy="0 0 0"/>
      <geometry><box size="1 0.56 0.1"/></geometry>
    </collision>
    <collision name="base_block">
      <origin xyz="0 0 0.23" rpy="0 0 0"/>
      <geometry><box size="0.5 0.52 0.26"/></geometry>
    </collision>
  </link>
  <link name="Table_Vertical">
    <!-- An ellipsoid (semi-axes 0.26 x 0.26 x 0.30 m), which URDF cannot describe: carm_table.shapes.yaml
         puts it in place of this bounding cylinder in both collision engines. -->
    <collision name="column">
      <origin xyz="0 0 -0.055" rpy="0 0 0"/>
      <geometry><cylinder radius="0.26" length="0.6"/></geometry>
    </collision>
    <collision name="column_foot">
      <origin xyz="0 0 -0.2075" rpy="0 0 0"/>
      <geometry><box size="0.5 0.52 0.305"/></geometry>
    </collision>
  </link>
  <link name="Table_Trend"/>
  <link name="Table_Tilt"/>
  <link name="Table_Longitudinal"/>
  <link name="Table_Transverse"/>
  <link name="Table_EndEffector">
    <collision name="table_top">
      <origin xyz="-0.0375 0 0" rpy="0 0 0"/>
      <geometry><box size="0.075 0.56 2"/></geometry>
    </collision>
  </link>
  <joint name="CArm_Base_jnt" type="fixed">
    <parent link="base"/>
    <child link="CArm_Base"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <joint name="CArm_Lateral_jnt" type="prismatic">
    <parent link="CArm_Base"/>
    <child link="CArm_Lateral"/>
    <origin xyz="0 0 0" rpy="0 1.5707963268 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.5" upper="0.5" effort="1000" velocity="1"/>
  </joint>
  <joint name="CArm_Vertical_jnt" type="prismatic">
    <parent link="CArm_Lateral"/>
    <child link="CArm_Vertical"/>
    <origin xyz="-0.89 0 0" rpy="0 -1.5707963268 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0" upper="0.46" effort="1000" velocity="1"/>
  </joint>
  <joint name="CArm_WigWag_jnt" type="revolute">
    <parent link="CArm_Vertical"/>
    <child link="CArm_WigWag"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.1745329252" upper="0.1745329252" effort="1000" velocity="1"/>
  </joint>
  <joint name="CArm_Horizontal_jnt" type="prismatic">
    <parent link="CArm_WigWag"/>
    <child link="CArm_Horizontal"/>
    <origin xyz="0 0 0" rpy="-1.5707963268 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0" upper="0.15" effort="1000" velocity="1"/>
  </joint>
  <joint name="CArm_Tilt_jnt" type="revolute">
    <parent link="CArm_Horizontal"/>
    <child link="CArm_Tilt"/>
    <origin xyz="0 0 0.5" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.5707963268" upper="4.7123889804" effort="1000" velocity="1"/>
  </joint>
  <joint name="CArm_Orbital_jnt" type="revolute">
    <parent link="CArm_Tilt"/>
    <child link="CArm_Orbital"/>
    <origin xyz="0 0 1" rpy="1.5707963268 0 -1.5707963268"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.745329252" upper="1.745329252" effort="1000" velocity="1"/>
  </joint>
  <joint name="CArm_EndEffector_jnt" type="fixed">
    <parent link="CArm_Orbital"/>
    <child link="CArm_EndEffector"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <joint name="Table_Base_jnt" type="fixed">
    <parent link="CArm_Base"/>
    <child link="Table_Base"/>
    <origin xyz="0.4 1.575 0" rpy="0 0 0"/>
  </joint>
  <joint name="Table_Vertical_jnt" type="prismatic">
    <parent link="Table_Base"/>
    <child link="Table_Vertical"/>
    <origin xyz="0 0 0.36" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0" upper="0.36" effort="1000" velocity="1"/>
  </joint>
  <joint name="Table_Trend_jnt" type="fixed">
    <parent link="Table_Vertical"/>
    <child link="Table_Trend"/>
    <origin xyz="0 0 0.22" rpy="-1.5707963268 0 0"/>
  </joint>
  <joint name="Table_Tilt_jnt" type="fixed">
    <parent link="Table_Trend"/>
    <child link="Table_Tilt"/>
    <origin xyz="0 0 0" rpy="1.5707963268 0 -1.5707963268"/>
  </joint>
  <joint name="Table_Longitudinal_jnt" type="prismatic">
    <parent link="Table_Tilt"/>
    <child link="Table_Longitudinal"/>
    <origin xyz="0.025 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0" upper="0.7" effort="1000" velocity="1"/>
  </joint>
  <joint name="Table_Transverse_jnt" type="prismatic">
    <parent link="Table_Longitudinal"/>
    <child link="Table_Transverse"/>
    <origin xyz="0 0 0.05" rpy="1.5707963268 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.13" upper="0.13" effort="1000" velocity="1"/>
  </joint>
  <joint name="Table_EndEffector_jnt" type="fixed">
    <parent link="Table_Transverse"/>
    <child link="Table_EndEffector"/>
    <origin xyz="0.075 0 0" rpy="-1.5707963268 0 0"/>
  </joint>
</robot>
