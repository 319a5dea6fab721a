<?xml version="1.0"?>
<package format="2">
  <name>drawing_drake</name>
  <version>0.1.0</version>
  <description>Models of the drawing-drake station: a UR5e, a table and paper.</description>
  <maintainer email="dev@drawing-drake.invalid">drawing-drake</maintainer>
  <license>BSD-3-Clause</license>
</package>
