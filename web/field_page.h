// SPDX-License-Identifier: Apache-2.0
#pragma once
// The field page served at GET /: one self-contained HTML document (inline
// style and script, no external resources). It polls /api/status about
// twice a second and shows, per camera, the preview thumbnail with its
// detections drawn (labelled green, unlabelled amber, rejected red, too small
// magenta; a legend says so), the coverage heat map of stored observations
// with the preview's markers overlaid, the counts and the verdict; the rig's
// verdict and epoch count; buttons "Take epoch" and "Calibrate now"; and the
// latest report when the status names one. The reply to a button goes to
// #action (data-state waiting, done or refused), which the poll leaves alone. A token in the page's
// own URL
// (?token=T) is sent with every request it makes.
//
// Element ids the browser tests read: #rig-verdict, #epochs, #trigger,
// #calibrate, #action, #message, #report; per camera .camera[data-index] with
// .thumb (img), .heat (canvas), .labelled, .coded, .too-small, .clipped,
// .coverage, .verdict.

#include <string>

namespace rigcal::web {

const std::string& FieldPageHtml();

}  // namespace rigcal::web
