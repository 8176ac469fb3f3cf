// jpeg: colour as baseline JPEG (4:2:0, standard Huffman tables) through libjpeg(-turbo)
// directly: RGB in and out without OpenCV's BGR conversions and intermediate cv::Mat (0.6 of
// 2.2 ms per 640x480 keyframe). The files are byte for byte what cv::imencode writes at the same
// quality, and decode to the same pixels (a unit test compares both with OpenCV).
#include <csetjmp>
#include <cstdio>  // jpeglib.h needs FILE
#include <string>

#include <jpeglib.h>

#include "builtin_codecs.hpp"
#include "mapfuse/core/error.hpp"
#include "mapfuse/io/image_header.hpp"

namespace mapfuse::codec {
namespace {

/// libjpeg reports errors through error_exit, which must not return: it longjmps back to the
/// call (C++ exceptions must not cross libjpeg's C frames). Warnings (corrupt data that libjpeg
/// would paper over, e.g. a truncated stream filled with grey) are treated as errors.
struct ErrorManager {
  jpeg_error_mgr pub;
  std::jmp_buf jump;
  char message[JMSG_LENGTH_MAX];
};

[[noreturn]] void onError(j_common_ptr c) {
  auto* e = reinterpret_cast<ErrorManager*>(c->err);
  (*c->err->format_message)(c, e->message);
  std::longjmp(e->jump, 1);
}

void onMessage(j_common_ptr c, int level) {
  if (level < 0) onError(c);  // a warning: corrupt data
}

void installErrors(ErrorManager& err) {
  jpeg_std_error(&err.pub);
  err.pub.error_exit = onError;
  err.pub.emit_message = onMessage;
  err.message[0] = '\0';
}

/// Destination manager writing into a std::vector that grows by doubling.
struct VectorDestination {
  jpeg_destination_mgr pub;
  std::vector<std::uint8_t>* out;
};

void initDestination(j_compress_ptr c) {
  auto* d = reinterpret_cast<VectorDestination*>(c->dest);
  d->out->resize(64 * 1024);
  d->pub.next_output_byte = d->out->data();
  d->pub.free_in_buffer = d->out->size();
}

boolean emptyOutput(j_compress_ptr c) {
  auto* d = reinterpret_cast<VectorDestination*>(c->dest);
  const std::size_t used = d->out->size();  // libjpeg calls this only with the buffer full
  d->out->resize(2 * used);
  d->pub.next_output_byte = d->out->data() + used;
  d->pub.free_in_buffer = d->out->size() - used;
  return TRUE;
}

void termDestination(j_compress_ptr c) {
  auto* d = reinterpret_cast<VectorDestination*>(c->dest);
  d->out->resize(d->out->size() - d->pub.free_in_buffer);
}

std::vector<std::uint8_t> encodeJpegRgb(const std::uint8_t* rgb, int width, int height, int quality,
                                        bool optimize) {
  std::vector<std::uint8_t> out;
  std::vector<JSAMPROW> rows(static_cast<std::size_t>(height));
  for (int v = 0; v < height; ++v)
    rows[static_cast<std::size_t>(v)] =
        const_cast<JSAMPROW>(rgb + static_cast<std::size_t>(v) * width * 3);
  jpeg_compress_struct cinfo;
  ErrorManager err;
  cinfo.err = &err.pub;
  installErrors(err);
  VectorDestination dest;
  if (setjmp(err.jump)) {
    jpeg_destroy_compress(&cinfo);
    throw InputError(std::string("keyframe colour: JPEG encoding failed (") + err.message + ")");
  }
  jpeg_create_compress(&cinfo);
  dest.pub.init_destination = initDestination;
  dest.pub.empty_output_buffer = emptyOutput;
  dest.pub.term_destination = termDestination;
  dest.out = &out;
  cinfo.dest = &dest.pub;
  cinfo.image_width = static_cast<JDIMENSION>(width);
  cinfo.image_height = static_cast<JDIMENSION>(height);
  cinfo.input_components = 3;
  cinfo.in_color_space = JCS_RGB;
  jpeg_set_defaults(&cinfo);  // 4:2:0, baseline, standard Huffman tables, as cv::imencode
  jpeg_set_quality(&cinfo, quality, TRUE);
  cinfo.optimize_coding = optimize ? TRUE : FALSE;  // lossless: only the entropy coding changes
  jpeg_start_compress(&cinfo, TRUE);
  jpeg_write_scanlines(&cinfo, rows.data(), static_cast<JDIMENSION>(height));
  jpeg_finish_compress(&cinfo);
  jpeg_destroy_compress(&cinfo);
  return out;
}

ColorImage decodeJpegRgb(const std::uint8_t* data, std::size_t size, long long max_pixels,
                         const char* what) {
  ColorImage image;
  jpeg_decompress_struct cinfo;
  ErrorManager err;
  cinfo.err = &err.pub;
  installErrors(err);
  if (setjmp(err.jump)) {
    jpeg_destroy_decompress(&cinfo);
    throw InputError(std::string("keyframe ") + what + ": corrupt or truncated JPEG (" +
                     err.message + ")");
  }
  jpeg_create_decompress(&cinfo);
  jpeg_mem_src(&cinfo, const_cast<unsigned char*>(data), static_cast<unsigned long>(size));
  jpeg_read_header(&cinfo, TRUE);
  const long long pixels = static_cast<long long>(cinfo.image_width) * cinfo.image_height;
  if (pixels == 0 || pixels > max_pixels) {
    const std::string claimed =
        std::to_string(cinfo.image_width) + "x" + std::to_string(cinfo.image_height);
    jpeg_destroy_decompress(&cinfo);
    throw InputError(std::string("keyframe ") + what + ": bad size " + claimed);
  }
  cinfo.out_color_space = JCS_RGB;
  // libjpeg's defaults (accurate IDCT, fancy upsampling), as cv::imdecode: the same pixels as
  // before. The fast IDCT with merged upsampling saved 0.17 of 0.89 ms per kitchen keyframe but
  // moved the decoded colour from 54.7 to 42.4 dB PSNR against the input (q80), so it is not
  // used.
  cinfo.dct_method = JDCT_ISLOW;
  cinfo.do_fancy_upsampling = TRUE;
  jpeg_start_decompress(&cinfo);
  if (cinfo.output_components != 3) {
    jpeg_destroy_decompress(&cinfo);
    throw InputError(std::string("keyframe ") + what + ": JPEG does not decode to RGB");
  }
  image = ColorImage(static_cast<int>(cinfo.output_width), static_cast<int>(cinfo.output_height));
  std::uint8_t* const rgb = image.data();
  const std::size_t stride = static_cast<std::size_t>(cinfo.output_width) * 3;
  while (cinfo.output_scanline < cinfo.output_height) {
    JSAMPROW rows[16];
    const JDIMENSION left = cinfo.output_height - cinfo.output_scanline;
    const JDIMENSION n = left < 16 ? left : 16;
    for (JDIMENSION k = 0; k < n; ++k) rows[k] = rgb + (cinfo.output_scanline + k) * stride;
    jpeg_read_scanlines(&cinfo, rows, n);
  }
  jpeg_finish_decompress(&cinfo);
  jpeg_destroy_decompress(&cinfo);
  return image;
}

}  // namespace

std::vector<std::uint8_t> JpegColor::doEncode(const ColorImage& color) const {
  return encodeJpegRgb(color.data(), color.width(), color.height(), params_.quality,
                       params_.optimize);
}

ColorImage JpegColor::doDecode(const std::uint8_t* data, std::size_t size) const {
  if (io::detail::encodedImageSize(data, size).kind != io::detail::EncodedSize::kRead)
    throw InputError("keyframe colour: not a PNG or JPEG image");
  return decodeJpegRgb(data, size, kMaxPixels, "colour");
}

}  // namespace mapfuse::codec
