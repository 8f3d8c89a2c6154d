#version 330
// Points arrive in the model frame; mvp = projection @ world2cam @ model2world, where the
// camera frame is OpenCV's (x right, y down, z forward). See app/render/projection.py.
uniform mat4 mvp;
in vec3 in_pos;
in vec2 in_uv;
out vec2 v_uv;
void main() {
    v_uv = in_uv;
    gl_Position = mvp * vec4(in_pos, 1.0);
}
