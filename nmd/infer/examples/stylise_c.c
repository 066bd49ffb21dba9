/* Example host in C: loads the shipped model through the C ABI (from a file and
 * from memory), encodes the style of one synthetic clip, transfers another to
 * it, blends two styles, locks the feet of the transfer (when the checkpoint
 * carries a rig), streams frames, plain and foot-locked, and a crowd of
 * characters in one stream batch. Exits 1 if any call fails or an
 * output is not a unit quaternion, so CI catches a broken ABI.
 * Usage: nmd_example_c MODEL.safetensors */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "nmd_c.h"

/* A clip of `frames` frames: every joint swings about its own axis, with the
 * given speed (radians per frame) and amplitude (radians). */
static void make_clip(float* clip, int frames, int joints, float speed, float amplitude) {
  for (int f = 0; f < frames; ++f)
    for (int j = 0; j < joints; ++j) {
      const float angle = amplitude * sinf(speed * (float)f + 0.7f * (float)j);
      const float ax = (float)(j % 3 == 0), ay = (float)(j % 3 == 1), az = (float)(j % 3 == 2);
      float* q = clip + ((size_t)f * (size_t)joints + (size_t)j) * 4;
      q[0] = cosf(angle / 2), q[1] = ax * sinf(angle / 2), q[2] = ay * sinf(angle / 2),
      q[3] = az * sinf(angle / 2);
    }
}

/* 1 if every quaternion of `frames` frames is finite and of unit length. */
static int all_unit(const float* x, int frames, int joints) {
  for (int i = 0; i < frames * joints; ++i) {
    const float* q = x + (size_t)i * 4;
    const float n = sqrtf(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    if (!(fabsf(n - 1.0f) < 1e-4f)) return 0;
  }
  return 1;
}

static int check(int code, const char* what) {
  if (code != NMD_OK)
    fprintf(stderr, "nmd_example_c: %s failed (%d): %s\n", what, code, nmd_last_error());
  return code == NMD_OK;
}

static unsigned char* read_all(const char* path, size_t* size) {
  FILE* f = fopen(path, "rb");
  if (!f) return NULL;
  fseek(f, 0, SEEK_END);
  const long n = ftell(f);
  fseek(f, 0, SEEK_SET);
  unsigned char* bytes = n > 0 ? (unsigned char*)malloc((size_t)n) : NULL;
  *size = bytes && fread(bytes, 1, (size_t)n, f) == (size_t)n ? (size_t)n : 0;
  fclose(f);
  return bytes;
}

int main(int argc, char** argv) {
  if (argc != 2) {
    fprintf(stderr, "usage: nmd_example_c MODEL.safetensors\n");
    return 2;
  }
  nmd_model* model = NULL;
  if (!check(nmd_model_create_from_file(argv[1], &model), "nmd_model_create_from_file")) return 1;
  nmd_model_info info;
  if (!check(nmd_model_get_info(model, &info), "nmd_model_get_info")) return 1;
  printf("model: %d joints (%d floats a frame), windows of %d frames, style codes of %d, %.2f MB\n",
         info.joints, info.features, info.window_frames, info.style_dim,
         (double)info.weight_bytes / 1e6);
  printf("joints: %s ... %s\n", nmd_model_joint_name(model, 0),
         nmd_model_joint_name(model, info.joints - 1));

  /* The same checkpoint from memory, as a game would load it from its assets. */
  size_t size = 0;
  unsigned char* bytes = read_all(argv[1], &size);
  nmd_model* from_memory = NULL;
  int ok = bytes != NULL &&
           check(nmd_model_create_from_memory(bytes, size, &from_memory), "create_from_memory");
  free(bytes); /* the model keeps its own copy of the weights */
  nmd_model_destroy(from_memory);

  const int J = info.joints, D = info.features, S = info.style_dim;
  const int style_frames = 90, content_frames = 45, stream_frames = 120;
  float* style_clip = (float*)malloc(sizeof(float) * (size_t)(style_frames * D));
  float* content = (float*)malloc(sizeof(float) * (size_t)(stream_frames * D));
  float* out = (float*)malloc(sizeof(float) * (size_t)(stream_frames * D));
  float* code = (float*)malloc(sizeof(float) * (size_t)S);
  float* own = (float*)malloc(sizeof(float) * (size_t)S);
  /* The root joint's world position per frame, as the engine has it: here
   * walking forward at 1.2 m/s, hip height 90 cm, 30 fps. */
  float* root = (float*)malloc(sizeof(float) * (size_t)(stream_frames * 3));
  for (int f = 0; f < stream_frames; ++f)
    root[3 * f] = 0.0f, root[3 * f + 1] = 90.0f, root[3 * f + 2] = 4.0f * (float)f;
  make_clip(style_clip, style_frames, J, 0.35f, 0.6f); /* quick and wide */
  make_clip(content, stream_frames, J, 0.08f, 0.2f);   /* slow and small */

  nmd_session* session = NULL;
  ok = ok && check(nmd_session_create(model, 0, &session), "nmd_session_create");
  ok = ok && check(nmd_encode_style(session, style_clip, style_frames, code), "nmd_encode_style");
  ok = ok && check(nmd_transfer(session, content, content_frames, code, out), "nmd_transfer");
  if (ok && !all_unit(out, content_frames, J)) {
    fprintf(stderr, "nmd_example_c: the transfer's output is not unit quaternions\n");
    ok = 0;
  }
  /* Half-way between the content clip's own style and the style clip's. */
  ok = ok && check(nmd_encode_style(session, content, content_frames, own), "encode own style");
  ok = ok && check(nmd_blend_styles(own, code, 0.5f, S, own), "nmd_blend_styles");
  ok = ok && check(nmd_transfer(session, content, content_frames, own, out), "blended transfer");
  /* The feet pinned where the content clip plants them (needs the rig that
   * nmd export writes into a checkpoint). */
  const int has_rig = nmd_model_has_rig(model);
  if (ok && has_rig) {
    ok = check(nmd_foot_lock(model, content, root, content_frames, out), "nmd_foot_lock") &&
         all_unit(out, content_frames, J);
    if (!ok) fprintf(stderr, "nmd_example_c: the foot lock failed\n");
  }
  /* A null clip is refused with a message, not a crash. */
  if (ok && (nmd_transfer(session, NULL, 10, code, out) != NMD_ERROR_INVALID_ARGUMENT ||
             nmd_last_error()[0] == '\0')) {
    fprintf(stderr, "nmd_example_c: a null clip was not refused\n");
    ok = 0;
  }

  nmd_stream* stream = NULL;
  int stylised_frames = 0;
  ok = ok && check(nmd_stream_create(model, 0, -1, &stream), "nmd_stream_create");
  ok = ok && check(nmd_stream_set_style(stream, code), "nmd_stream_set_style");
  for (int f = 0; ok && f < stream_frames; ++f) {
    int32_t stylised = 0;
    ok = check(nmd_stream_push(stream, content + (size_t)f * (size_t)D, out + (size_t)f * (size_t)D,
                               &stylised),
               "nmd_stream_push");
    stylised_frames += stylised;
  }
  if (ok && (!all_unit(out, stream_frames, J) || stylised_frames == 0)) {
    fprintf(stderr, "nmd_example_c: the stream's output is wrong\n");
    ok = 0;
  }
  if (ok)
    printf("transfer of %d frames ok%s; stream: delay %d frames, %d of %d frames stylised\n",
           content_frames, has_rig ? ", feet locked" : "", nmd_stream_delay(stream),
           stylised_frames, stream_frames);
  /* The same stream again, its feet locked frame by frame: the root's world
   * position goes in with each frame, and the root to play the output frame
   * on (the input's, delay frames back, lowered so the decoded legs reach the
   * ground) comes out. */
  ok = ok && check(nmd_stream_reset(stream), "nmd_stream_reset");
  for (int f = 0; ok && has_rig && f < stream_frames; ++f) {
    float root_out[3] = {0, 0, 0};
    ok = check(nmd_stream_push_locked_root(stream, content + (size_t)f * (size_t)D, root + 3 * f,
                                           out + (size_t)f * (size_t)D, root_out, NULL),
               "nmd_stream_push_locked_root");
  }
  if (ok && has_rig && !all_unit(out, stream_frames, J)) {
    fprintf(stderr, "nmd_example_c: the locked stream's output is wrong\n");
    ok = 0;
  }
  if (ok && has_rig) printf("stream with the feet locked: %d frames ok\n", stream_frames);

  /* A crowd: 4 characters in one batch, each with its own style and delay,
   * all stepped by one call per frame (character c plays the content from
   * frame 8 c, wrapping round). */
  enum { kCrowd = 4 };
  const int32_t delays[kCrowd] = {-1, 7, 31, 15};
  nmd_stream_batch* crowd = NULL;
  float* poses = (float*)malloc(sizeof(float) * (size_t)(kCrowd * D));
  float* styled = (float*)malloc(sizeof(float) * (size_t)(kCrowd * D));
  int crowd_stylised = 0;
  ok = ok && poses != NULL && styled != NULL &&
       check(nmd_stream_batch_create(model, kCrowd, 0, delays, &crowd), "nmd_stream_batch_create");
  for (int c = 0; ok && c < kCrowd; ++c)
    ok = check(nmd_stream_batch_set_style(crowd, c, c % 2 ? own : code),
               "nmd_stream_batch_set_style");
  for (int f = 0; ok && f < stream_frames; ++f) {
    int32_t flags[kCrowd];
    for (int c = 0; c < kCrowd; ++c)
      for (int i = 0; i < D; ++i)
        poses[c * D + i] = content[(size_t)((f + 8 * c) % stream_frames) * (size_t)D + (size_t)i];
    ok = check(nmd_stream_batch_push(crowd, poses, styled, flags), "nmd_stream_batch_push") &&
         all_unit(styled, kCrowd, J);
    for (int c = 0; c < kCrowd; ++c) crowd_stylised += flags[c];
  }
  if (ok && crowd_stylised == 0) {
    fprintf(stderr, "nmd_example_c: the crowd was never stylised\n");
    ok = 0;
  }
  if (ok)
    printf("crowd of %d characters in one batch: %d of %d character-frames stylised\n", kCrowd,
           crowd_stylised, kCrowd * stream_frames);
  nmd_stream_batch_destroy(crowd);
  free(poses), free(styled);

  nmd_stream_destroy(stream);
  nmd_session_destroy(session);
  nmd_model_destroy(model);
  free(style_clip), free(content), free(out), free(code), free(own), free(root);
  return ok ? 0 : 1;
}
