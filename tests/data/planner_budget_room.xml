<!-- A closed grey room (albedo 0.3) around a sphere, unbounded depth: light past a few bounces is a small, measurable part of the image, which an error budget may drop (tests/planner/test_budget.py). -->
<scene version="3.0.0">
  <integrator type="path"><integer name="max_depth" value="-1"/></integrator>
  <sensor type="perspective">
    <float name="fov" value="75"/>
    <transform name="to_world"><lookat origin="0,0,1.9" target="0,0,0" up="0,1,0"/></transform>
    <sampler type="independent"><integer name="sample_count" value="16"/></sampler>
    <film type="hdrfilm"><integer name="width" value="64"/><integer name="height" value="48"/></film>
  </sensor>
  <bsdf type="diffuse" id="wall"><rgb name="reflectance" value="0.3"/></bsdf>
  <shape type="cube"><transform name="to_world"><scale value="2"/></transform><ref id="wall"/>
    <boolean name="flip_normals" value="true"/></shape>
  <shape type="sphere"><float name="radius" value="0.6"/><ref id="wall"/></shape>
  <shape type="rectangle"><transform name="to_world"><rotate x="1" angle="90"/><scale value="0.5"/><translate y="1.99"/></transform>
    <emitter type="area"><rgb name="radiance" value="10"/></emitter></shape>
</scene>
