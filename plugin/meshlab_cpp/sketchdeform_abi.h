/* The C interface between the sketchdeform MeshLab plugin and the Python package (ctypes, in
 * sketchdeform/meshlab.py: _declare states the same signatures, and a test reads this file
 * to check that both name the same functions). The package calls sketchdeform_abi_version()
 * when it loads the plugin and refuses one built for another version of this interface.
 * Change SKETCHDEFORM_ABI_VERSION with any change below (and meshlab.ABI_VERSION with it).
 * SPDX-License-Identifier: GPL-3.0-or-later */
#ifndef SKETCHDEFORM_ABI_H
#define SKETCHDEFORM_ABI_H

#define SKETCHDEFORM_ABI_VERSION 2

/* The line protocol between the plugin and `sketchdeform meshlab-worker` (meshlab.py's
 * WORKER_PROTOCOL; the worker's first line names it, and the plugin checks it). */
#define SKETCHDEFORM_WORKER_PROTOCOL 1

/* The line protocol between the Sketch Deform edit tool and `sketchdeform meshlab-edit-worker`
 * (meshlab_edit.py's EDIT_PROTOCOL, checked the same way). */
#define SKETCHDEFORM_EDIT_PROTOCOL 1

#ifdef __cplusplus
#define SD_EXPORT extern "C" __attribute__((visibility("default")))
#else
#define SD_EXPORT __attribute__((visibility("default")))
#endif

/* The package's handler: computes one filter call (its python name, its parameters as JSON)
 * on the context ``ctx``, through the sd_* functions below; 0 on success. */
typedef int (*sketchdeform_handler)(const char* filter, const char* params_json, void* ctx);

SD_EXPORT int sketchdeform_abi_version(void);
SD_EXPORT const char* sketchdeform_meshlab_version(void);
SD_EXPORT void sketchdeform_set_handler(sketchdeform_handler h);
SD_EXPORT const char* sketchdeform_filter_docs(void);

/* From now on, exit() flushes the C streams and ends the process with its status before the
 * exit-time destructors of the libraries loaded before the plugin (pymeshlab's, MeshLab's,
 * Qt's) run: the package calls it when pymeshlab was loaded off the main thread, where those
 * destructors abort on a corrupted heap (README: Troubleshooting). Idempotent. */
SD_EXPORT void sketchdeform_skip_exit_destructors(void);

/* the context of one call: the input mesh in, the results out */
SD_EXPORT long long sd_vertex_count(void* ctx);
SD_EXPORT long long sd_face_count(void* ctx);
SD_EXPORT void sd_get_mesh(void* ctx, double* V, int* F);
SD_EXPORT void sd_set_mesh(void* ctx, const double* V, long long nv, const int* F, long long nf);
/* where a refined mesh (sd_set_mesh) lies in the input: its first n_input vertices are the
 * input's; new vertex k is the point of weights vw[3k..3k+2] over the input vertices
 * vf[3k..3k+2]; face f lies in input face fp[f], its corner c at the weights
 * cw[9f+3c..9f+3c+2] over that face's corners (refinement.InputOrigin) */
SD_EXPORT void sd_set_origin(void* ctx, long long n_input, const int* vf, const double* vw,
                             long long k, const int* fp, const double* cw, long long nf);
SD_EXPORT void sd_set_quality(void* ctx, const double* q, long long n);
SD_EXPORT void sd_set_selection(void* ctx, const unsigned char* v, long long nv,
                                const unsigned char* f, long long nf);
SD_EXPORT void sd_add_layer(void* ctx, const char* name, const double* V, long long nv,
                            const int* F, long long nf);
SD_EXPORT void sd_set_error(void* ctx, const char* msg);
SD_EXPORT void sd_log(void* ctx, const char* msg);
SD_EXPORT void sd_progress(void* ctx, int percent, const char* msg);

#endif
