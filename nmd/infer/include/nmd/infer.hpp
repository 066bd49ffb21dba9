// The embeddable NMD inference library (docs/embedding.md): header-only, Eigen
// and the standard library alone, no exceptions, no RTTI, no threads, no
// logging. Load a Model once; give each thread or character its own Session
// (whole clips) or Stream (live frames); after their init() no call allocates
// or throws, and every call returns a Status.
//
//   nmd::infer::Model model;
//   if (!model.load_file("nmd-bandai2.safetensors")) { /* model.error() */ }
//   nmd::infer::Session session;
//   session.init(model);
//   session.encode_style(style_clip, style_frames, code);        // S floats
//   session.transfer(content_clip, content_frames, code, out);   // frames x D floats
#pragma once

#include "nmd/infer/foot_lock_stream.hpp"
#include "nmd/infer/model.hpp"
#include "nmd/infer/session.hpp"
#include "nmd/infer/side_lean.hpp"
#include "nmd/infer/status.hpp"
#include "nmd/infer/stream.hpp"
#include "nmd/infer/stream_batch.hpp"
#include "nmd/infer/style.hpp"
