#pragma once
/// \file Image files in and out, with the checks of CONVENTIONS.md ("Images"): 8- or 16-bit
/// grayscale PNG/TIFF, colour converted to gray, left and right of one frame alike in size and
/// depth. Every failure is an ImageError that names the file.
#include "moire_pcl/common/stereo_frame.h"

#include <opencv2/core.hpp>

#include <string>
#include <vector>

namespace moire_pcl {

/// Reads an image as CV_8UC1 or CV_16UC1 (colour is converted to gray, alpha dropped).
/// Throws ImageError when the file is missing, unreadable, empty or of another depth.
cv::Mat readGrayImage(const std::string& path);

/// Splits a comma-separated list ("a.png,b.png"), dropping empty items.
std::vector<std::string> splitList(const std::string& list);

/// Loads one frame (N images per camera for phase shifting) and checks it: equal counts, equal
/// sizes and depths, and `expected_size` when it is non-empty.
StereoFrame loadStereoFrame(const std::vector<std::string>& left, const std::vector<std::string>& right,
                            cv::Size expected_size = cv::Size());

/// Writes an image through a temporary file and a rename, so a failure leaves no partial file.
/// Throws IoError.
void writeImageAtomic(const std::string& path, const cv::Mat& image);

/// Colour-mapped depth (TURBO) of an organized depth image (CV_32F, metres, NaN = none),
/// black where there is no point; `dilate_px` widens the sparse edge points for viewing.
/// z range: [z_min, z_max], or the data's 1st-99th percentile when z_min >= z_max.
/// Throws ImageError for another image type, ParameterError for a negative `dilate_px`.
cv::Mat colorizeDepth(const cv::Mat& depth_m, double z_min = 0, double z_max = 0, int dilate_px = 1);

/// A side-by-side panel for a quick look at a frame: left image | right image | depth map, each
/// labelled (8-bit BGR). `depth_color` comes from colorizeDepth().
cv::Mat makePreview(const cv::Mat& left, const cv::Mat& right, const cv::Mat& depth_color,
                    const std::string& caption = "");

}  // namespace moire_pcl
