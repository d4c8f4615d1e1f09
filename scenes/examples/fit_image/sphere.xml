<!-- fit-image example: a sphere (BSDF id "material") before a calibrated camera, under the studio probe and a key light -->
<scene version="3.0.0">
    <default name="spp" value="16"/>
    <default name="base_color" value="0.5, 0.5, 0.5"/>
    <default name="roughness" value="0.5"/>
    <default name="metallic" value="0.0"/>

    <integrator type="path">
        <integer name="max_depth" value="4"/>
    </integrator>

    <sensor type="perspective">
        <float name="fov" value="32"/>
        <transform name="to_world">
            <lookat origin="0, 0, 4" target="0, 0, 0" up="0, 1, 0"/>
        </transform>
        <film type="hdrfilm">
            <integer name="width" value="96"/>
            <integer name="height" value="96"/>
            <string name="pixel_format" value="rgb"/>
            <rfilter type="box"/>
        </film>
        <sampler type="independent">
            <integer name="sample_count" value="$spp"/>
        </sampler>
    </sensor>

    <shape type="sphere">
        <bsdf type="disney" id="material">
            <rgb name="base_color" value="$base_color"/>
            <float name="roughness" value="$roughness"/>
            <float name="metallic" value="$metallic"/>
        </bsdf>
    </shape>

    <emitter type="envmap">
        <string name="filename" value="../../probes/studio.exr"/>
    </emitter>
    <emitter type="point">
        <point name="position" x="-2" y="2.5" z="3"/>
        <rgb name="intensity" value="25"/>
    </emitter>
</scene>
