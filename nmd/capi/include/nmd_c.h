/* The C ABI of the NMD inference library (libnmd_c): for hosts that bind C
 * (Unity's P/Invoke, Godot's GDExtension, plain C engines). A thin wrapper over
 * nmd/infer.hpp; docs/embedding.md describes the data layout and threading.
 *
 * Every function returns NMD_OK (0) or an error code; on error,
 * nmd_last_error() returns a message for the calling thread. A model is
 * immutable once created and may be shared by sessions and streams on any
 * threads; a session or stream belongs to one thread at a time. After a
 * session or stream is created, no call allocates (nmd_foot_lock does: it is
 * a whole-clip call with no handle).
 *
 * Frames: D = 4 J floats, the unit quaternions (w, x, y, z) of the model's J
 * rotating joints (nmd_model_joint_name) in order; a clip of F frames is F * D
 * floats, frame f at offset f * D. A style code is S floats (unit length). */
#ifndef NMD_C_H
#define NMD_C_H

#include <stddef.h>
#include <stdint.h>

#if defined(_WIN32)
#if defined(NMD_C_BUILDING)
#define NMD_C_API __declspec(dllexport)
#else
#define NMD_C_API __declspec(dllimport)
#endif
#else
#define NMD_C_API __attribute__((visibility("default")))
#endif

#ifdef __cplusplus
extern "C" {
#endif

enum {
  NMD_OK = 0,
  NMD_ERROR_IO = 1,               /* the checkpoint file cannot be read */
  NMD_ERROR_FORMAT = 2,           /* not a valid NMD checkpoint */
  NMD_ERROR_INVALID_ARGUMENT = 3, /* null pointer, frame count < 1, option out of range */
  NMD_ERROR_NOT_READY = 4,        /* no style set on a stream, or an unusable handle */
  NMD_ERROR_NUMERIC = 5           /* non-finite input, or a style code of zero length */
};

typedef struct nmd_model nmd_model;
typedef struct nmd_session nmd_session;
typedef struct nmd_stream nmd_stream;
typedef struct nmd_stream_batch nmd_stream_batch;

typedef struct nmd_model_info {
  int32_t features;         /* D floats per frame: 4 J, + 4 + K grounded channels */
  int32_t joints;           /* J */
  int32_t window_frames;    /* T, frames per model window */
  int32_t style_dim;        /* S, floats per style code */
  int32_t content_segments; /* content codes per window */
  int64_t weight_bytes;     /* memory held by the model */
} nmd_model_info;

/* The message of the calling thread's last failed call ("" if none). */
NMD_C_API const char* nmd_last_error(void);

/* Models: load (validated once), query, destroy. */
NMD_C_API int nmd_model_create_from_file(const char* path, nmd_model** out);
NMD_C_API int nmd_model_create_from_memory(const void* data, size_t size, nmd_model** out);
NMD_C_API void nmd_model_destroy(nmd_model* model);
NMD_C_API int nmd_model_get_info(const nmd_model* model, nmd_model_info* info);
/* Name of rotating joint j (0 <= j < J), or NULL. Valid while the model lives. */
NMD_C_API const char* nmd_model_joint_name(const nmd_model* model, int32_t j);

/* Sessions: whole clips, windows every `hop` frames (0: the default 8). The
 * model must outlive the session. */
NMD_C_API int nmd_session_create(const nmd_model* model, int32_t hop, nmd_session** out);
NMD_C_API void nmd_session_destroy(nmd_session* session);
/* code (S floats) = the unit style code of a clip of `frames` frames. */
NMD_C_API int nmd_encode_style(nmd_session* session, const float* clip, int64_t frames,
                               float* code);
/* out (frames * D floats) = the content clip in the style of `code`. */
NMD_C_API int nmd_transfer(nmd_session* session, const float* content, int64_t frames,
                           const float* code, float* out);
/* out = normalize((1 - a) x + a y), S floats; out may alias x or y. */
NMD_C_API int nmd_blend_styles(const float* x, const float* y, float a, int32_t style_dim,
                               float* out);
/* out = two outputs of nmd_transfer for the same content clip (p with one code,
   q with another) mixed joint by joint: per unit quaternion, normalize((1 - a) p
   + a q) with q in p's hemisphere; frames * D floats, a in [0, 1]; out may alias
   p or q. The style strength dial that stays on trained codes (infer/style.hpp). */
NMD_C_API int nmd_blend_motions(const float* p, const float* q, float a, int64_t floats,
                                float* out);

/* Foot lock (nmd/infer/foot_lock.hpp), after nmd_transfer: out (frames * D
 * floats, in and out) is the transferred clip, changed in place so the feet
 * stand where `content` (the clip it was transferred from, frames * D) plants
 * them. root_positions (frames * 3 floats, x y z per frame) is the root
 * joint's world position per frame: the path both clips walk (the output
 * keeps the content's root: `nmd transfer --foot-lock-root content`; for nmd
 * transfer's default see nmd_foot_lock_root). 30 fps, the model's rate. Needs a checkpoint
 * with a rig (re-save an older one with `nmd export IN OUT`; else
 * NMD_ERROR_NOT_READY). Allocates its buffers per call (unlike sessions);
 * out is unchanged on error. */
NMD_C_API int nmd_foot_lock(const nmd_model* model, const float* content,
                            const float* root_positions, int64_t frames, float* out);
/* nmd_foot_lock with the root lowered first (nmd transfer's default lock,
 * nmd/infer/foot_lock.hpp FootLockT::ground_root): by the decoded feet's
 * float over the content's planted height, smoothed over 11 frames, so the
 * lock grounds the feet without straightening the decoded legs. root_out
 * (frames * 3 floats, world positions; may be root_positions) receives the
 * root to play the locked clip on. out and root_out are unchanged on error. */
NMD_C_API int nmd_foot_lock_root(const nmd_model* model, const float* content,
                                 const float* root_positions, int64_t frames, float* out,
                                 float* root_out);
/* 1 when the model carries a rig (nmd_foot_lock can run), else 0. */
NMD_C_API int nmd_model_has_rig(const nmd_model* model);

/* Streams: live frames. hop 0 = 8; delay -1 = 2 hop - 1 frames (see
 * nmd/infer/stream.hpp: hop - 1 <= delay <= T - 1). */
NMD_C_API int nmd_stream_create(const nmd_model* model, int32_t hop, int32_t delay,
                                nmd_stream** out);
NMD_C_API void nmd_stream_destroy(nmd_stream* stream);
NMD_C_API int nmd_stream_set_style(nmd_stream* stream, const float* code);
/* Pushes frame t (D floats); out (D floats) = frame t - delay, stylised (and
 * *stylised = 1) once the first window has run, else the input passed through.
 * stylised may be NULL. */
NMD_C_API int nmd_stream_push(nmd_stream* stream, const float* frame, float* out,
                              int32_t* stylised);
/* nmd_stream_push with the feet locked (nmd/infer/foot_lock_stream.hpp):
 * root_position (3 floats) is the root joint's world position at frame t, and
 * out = frame t - delay with its legs moved so the feet stand where the
 * pushed frames plant them, the lock nmd_foot_lock applies to whole clips,
 * made causal (the stream's delay is its lookahead; no latency is added).
 * The output's root is the caller's, delay frames back. Needs a rig (else
 * NMD_ERROR_NOT_READY). Push every frame of a stream this way or none (after
 * plain pushes, nmd_stream_reset first). */
NMD_C_API int nmd_stream_push_locked(nmd_stream* stream, const float* frame,
                                     const float* root_position, float* out, int32_t* stylised);
/* nmd_stream_push_locked with the root lowered first, as nmd_foot_lock_root
 * lowers a whole clip's (nmd transfer's default lock), made causal: by the
 * decoded feet's float over the content's planted height, in an exponential
 * average over 6 frames, so the lock grounds the feet without straightening
 * the decoded legs. root_out (3 floats, a world position) receives the root
 * of the output frame t - delay to play it on; before the stream's first
 * locked frame (the warm-up pass-through) it is left as it is. The same
 * rules as nmd_stream_push_locked (push every frame of a stream one way). */
NMD_C_API int nmd_stream_push_locked_root(nmd_stream* stream, const float* frame,
                                          const float* root_position, float* out, float* root_out,
                                          int32_t* stylised);
/* Forgets the frames pushed so far (a cut); keeps the style. */
NMD_C_API int nmd_stream_reset(nmd_stream* stream);
/* The stream's delay in frames, or -1 for a null stream. */
NMD_C_API int32_t nmd_stream_delay(const nmd_stream* stream);

/* Stream batches: `characters` independent streams (each its own style,
 * delay, frames and reset, as nmd_stream's) stepped in one call that shares
 * the weights and runs them as matrix-matrix products: cheaper per character
 * than one nmd_stream each (docs/embedding.md). hop 0 = 8, the batch's;
 * delays: `characters` delays (each -1 = 2 hop - 1), or NULL for the default
 * for all. Threads: a batch belongs to one thread at a time; batches on
 * different threads may share one model. */
NMD_C_API int nmd_stream_batch_create(const nmd_model* model, int32_t characters, int32_t hop,
                                      const int32_t* delays, nmd_stream_batch** out);
NMD_C_API void nmd_stream_batch_destroy(nmd_stream_batch* batch);
/* Character c's style code (S floats), from its next window on. */
NMD_C_API int nmd_stream_batch_set_style(nmd_stream_batch* batch, int32_t character,
                                         const float* code);
/* Pushes frame t_c of every character c: frames is characters * D floats,
 * character c's at c * D; out (the same size) gets each character's frame
 * t_c - delay_c, stylised (stylised[c] = 1) once its first window has run.
 * stylised (characters flags) may be NULL. Every character needs a style;
 * a non-finite frame refuses the whole push (no character advances). */
NMD_C_API int nmd_stream_batch_push(nmd_stream_batch* batch, const float* frames, float* out,
                                    int32_t* stylised);
/* Forgets character c's frames (a cut); keeps its style. */
NMD_C_API int nmd_stream_batch_reset(nmd_stream_batch* batch, int32_t character);
/* Character c's delay in frames, or -1 for a null batch or a bad index. */
NMD_C_API int32_t nmd_stream_batch_delay(const nmd_stream_batch* batch, int32_t character);

#ifdef __cplusplus
}
#endif

#endif /* NMD_C_H */
