<scene version="3.0.0">
    <default name="roughness" value="0.3"/>
    <default name="metallic" value="0"/>
    <integrator type="path"><integer name="max_depth" value="3"/></integrator>
    <sensor type="perspective">
        <float name="fov" value="30"/>
        <transform name="to_world"><lookat origin="0, 0, 4" target="0, 0, 0" up="0, 1, 0"/></transform>
        <film type="hdrfilm"><integer name="width" value="96"/><integer name="height" value="96"/></film>
        <sampler type="independent"><integer name="sample_count" value="32"/></sampler>
    </sensor>
    <emitter type="constant"><rgb name="radiance" value="0.3"/></emitter>
    <emitter type="directional"><vector name="direction" value="-1, -1, -1"/><rgb name="irradiance" value="3"/></emitter>
    <shape type="sphere">
        <bsdf type="disney">
            <rgb name="base_color" value="0.8, 0.3, 0.1"/>
            <float name="roughness" value="$roughness"/>
            <float name="metallic" value="$metallic"/>
        </bsdf>
    </shape>
</scene>
