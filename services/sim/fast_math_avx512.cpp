// The AVX-512 kernels of exp_batch and log10_batch (compiled with -mavx512f -mavx512vl and
// -ffp-contract=off; called only where fast_math.cpp found them to agree with the C library).
// They are glibc 2.36's exp and log10 on x86-64 CPUs with FMA (__exp_fma; __ieee754_log10,
// which calls __log_fma), eight lanes at a time: the same tables (from ARM's
// optimized-routines, MIT licence, as glibc ships them), the same constants, and the same
// operations in the same order, with a fused multiply-add exactly where glibc's build has one.
// A lane off the fast paths (exp: |x| < 2^-54 or >= 512 or not finite; log10: not a positive
// normal finite value) takes the std:: function.
// GCC 12's AVX-512 shift, convert and gather intrinsics start from _mm512_undefined_*(), which
// -Wmaybe-uninitialized reports when they inline (GCC bug 105593).
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#include <immintrin.h>

#include <cmath>
#include <cstdint>

#include "services/sim/fast_math.hpp"

namespace isac::sim::avx512 {

namespace {

// exp: tab[2i] = bits of the tail, tab[2i+1] = bits of 2^(i/128) - (i << 45).
alignas(64) constexpr uint64_t kExpTable[256] = {
    0x0000000000000000ull, 0x3ff0000000000000ull, 0x3c9b3b4f1a88bf6eull, 0x3feff63da9fb3335ull, 0xbc7160139cd8dc5dull,
    0x3fefec9a3e778061ull, 0xbc905e7a108766d1ull, 0x3fefe315e86e7f85ull, 0x3c8cd2523567f613ull, 0x3fefd9b0d3158574ull,
    0xbc8bce8023f98efaull, 0x3fefd06b29ddf6deull, 0x3c60f74e61e6c861ull, 0x3fefc74518759bc8ull, 0x3c90a3e45b33d399ull,
    0x3fefbe3ecac6f383ull, 0x3c979aa65d837b6dull, 0x3fefb5586cf9890full, 0x3c8eb51a92fdeffcull, 0x3fefac922b7247f7ull,
    0x3c3ebe3d702f9cd1ull, 0x3fefa3ec32d3d1a2ull, 0xbc6a033489906e0bull, 0x3fef9b66affed31bull, 0xbc9556522a2fbd0eull,
    0x3fef9301d0125b51ull, 0xbc5080ef8c4eea55ull, 0x3fef8abdc06c31ccull, 0xbc91c923b9d5f416ull, 0x3fef829aaea92de0ull,
    0x3c80d3e3e95c55afull, 0x3fef7a98c8a58e51ull, 0xbc801b15eaa59348ull, 0x3fef72b83c7d517bull, 0xbc8f1ff055de323dull,
    0x3fef6af9388c8deaull, 0x3c8b898c3f1353bfull, 0x3fef635beb6fcb75ull, 0xbc96d99c7611eb26ull, 0x3fef5be084045cd4ull,
    0x3c9aecf73e3a2f60ull, 0x3fef54873168b9aaull, 0xbc8fe782cb86389dull, 0x3fef4d5022fcd91dull, 0x3c8a6f4144a6c38dull,
    0x3fef463b88628cd6ull, 0x3c807a05b0e4047dull, 0x3fef3f49917ddc96ull, 0x3c968efde3a8a894ull, 0x3fef387a6e756238ull,
    0x3c875e18f274487dull, 0x3fef31ce4fb2a63full, 0x3c80472b981fe7f2ull, 0x3fef2b4565e27cddull, 0xbc96b87b3f71085eull,
    0x3fef24dfe1f56381ull, 0x3c82f7e16d09ab31ull, 0x3fef1e9df51fdee1ull, 0xbc3d219b1a6fbffaull, 0x3fef187fd0dad990ull,
    0x3c8b3782720c0ab4ull, 0x3fef1285a6e4030bull, 0x3c6e149289cecb8full, 0x3fef0cafa93e2f56ull, 0x3c834d754db0abb6ull,
    0x3fef06fe0a31b715ull, 0x3c864201e2ac744cull, 0x3fef0170fc4cd831ull, 0x3c8fdd395dd3f84aull, 0x3feefc08b26416ffull,
    0xbc86a3803b8e5b04ull, 0x3feef6c55f929ff1ull, 0xbc924aedcc4b5068ull, 0x3feef1a7373aa9cbull, 0xbc9907f81b512d8eull,
    0x3feeecae6d05d866ull, 0xbc71d1e83e9436d2ull, 0x3feee7db34e59ff7ull, 0xbc991919b3ce1b15ull, 0x3feee32dc313a8e5ull,
    0x3c859f48a72a4c6dull, 0x3feedea64c123422ull, 0xbc9312607a28698aull, 0x3feeda4504ac801cull, 0xbc58a78f4817895bull,
    0x3feed60a21f72e2aull, 0xbc7c2c9b67499a1bull, 0x3feed1f5d950a897ull, 0x3c4363ed60c2ac11ull, 0x3feece086061892dull,
    0x3c9666093b0664efull, 0x3feeca41ed1d0057ull, 0x3c6ecce1daa10379ull, 0x3feec6a2b5c13cd0ull, 0x3c93ff8e3f0f1230ull,
    0x3feec32af0d7d3deull, 0x3c7690cebb7aafb0ull, 0x3feebfdad5362a27ull, 0x3c931dbdeb54e077ull, 0x3feebcb299fddd0dull,
    0xbc8f94340071a38eull, 0x3feeb9b2769d2ca7ull, 0xbc87deccdc93a349ull, 0x3feeb6daa2cf6642ull, 0xbc78dec6bd0f385full,
    0x3feeb42b569d4f82ull, 0xbc861246ec7b5cf6ull, 0x3feeb1a4ca5d920full, 0x3c93350518fdd78eull, 0x3feeaf4736b527daull,
    0x3c7b98b72f8a9b05ull, 0x3feead12d497c7fdull, 0x3c9063e1e21c5409ull, 0x3feeab07dd485429ull, 0x3c34c7855019c6eaull,
    0x3feea9268a5946b7ull, 0x3c9432e62b64c035ull, 0x3feea76f15ad2148ull, 0xbc8ce44a6199769full, 0x3feea5e1b976dc09ull,
    0xbc8c33c53bef4da8ull, 0x3feea47eb03a5585ull, 0xbc845378892be9aeull, 0x3feea34634ccc320ull, 0xbc93cedd78565858ull,
    0x3feea23882552225ull, 0x3c5710aa807e1964ull, 0x3feea155d44ca973ull, 0xbc93b3efbf5e2228ull, 0x3feea09e667f3bcdull,
    0xbc6a12ad8734b982ull, 0x3feea012750bdabfull, 0xbc6367efb86da9eeull, 0x3fee9fb23c651a2full, 0xbc80dc3d54e08851ull,
    0x3fee9f7df9519484ull, 0xbc781f647e5a3ecfull, 0x3fee9f75e8ec5f74ull, 0xbc86ee4ac08b7db0ull, 0x3fee9f9a48a58174ull,
    0xbc8619321e55e68aull, 0x3fee9feb564267c9ull, 0x3c909ccb5e09d4d3ull, 0x3feea0694fde5d3full, 0xbc7b32dcb94da51dull,
    0x3feea11473eb0187ull, 0x3c94ecfd5467c06bull, 0x3feea1ed0130c132ull, 0x3c65ebe1abd66c55ull, 0x3feea2f336cf4e62ull,
    0xbc88a1c52fb3cf42ull, 0x3feea427543e1a12ull, 0xbc9369b6f13b3734ull, 0x3feea589994cce13ull, 0xbc805e843a19ff1eull,
    0x3feea71a4623c7adull, 0xbc94d450d872576eull, 0x3feea8d99b4492edull, 0x3c90ad675b0e8a00ull, 0x3feeaac7d98a6699ull,
    0x3c8db72fc1f0eab4ull, 0x3feeace5422aa0dbull, 0xbc65b6609cc5e7ffull, 0x3feeaf3216b5448cull, 0x3c7bf68359f35f44ull,
    0x3feeb1ae99157736ull, 0xbc93091fa71e3d83ull, 0x3feeb45b0b91ffc6ull, 0xbc5da9b88b6c1e29ull, 0x3feeb737b0cdc5e5ull,
    0xbc6c23f97c90b959ull, 0x3feeba44cbc8520full, 0xbc92434322f4f9aaull, 0x3feebd829fde4e50ull, 0xbc85ca6cd7668e4bull,
    0x3feec0f170ca07baull, 0x3c71affc2b91ce27ull, 0x3feec49182a3f090ull, 0x3c6dd235e10a73bbull, 0x3feec86319e32323ull,
    0xbc87c50422622263ull, 0x3feecc667b5de565ull, 0x3c8b1c86e3e231d5ull, 0x3feed09bec4a2d33ull, 0xbc91bbd1d3bcbb15ull,
    0x3feed503b23e255dull, 0x3c90cc319cee31d2ull, 0x3feed99e1330b358ull, 0x3c8469846e735ab3ull, 0x3feede6b5579fdbfull,
    0xbc82dfcd978e9db4ull, 0x3feee36bbfd3f37aull, 0x3c8c1a7792cb3387ull, 0x3feee89f995ad3adull, 0xbc907b8f4ad1d9faull,
    0x3feeee07298db666ull, 0xbc55c3d956dcaebaull, 0x3feef3a2b84f15fbull, 0xbc90a40e3da6f640ull, 0x3feef9728de5593aull,
    0xbc68d6f438ad9334ull, 0x3feeff76f2fb5e47ull, 0xbc91eee26b588a35ull, 0x3fef05b030a1064aull, 0x3c74ffd70a5fddcdull,
    0x3fef0c1e904bc1d2ull, 0xbc91bdfbfa9298acull, 0x3fef12c25bd71e09ull, 0x3c736eae30af0cb3ull, 0x3fef199bdd85529cull,
    0x3c8ee3325c9ffd94ull, 0x3fef20ab5fffd07aull, 0x3c84e08fd10959acull, 0x3fef27f12e57d14bull, 0x3c63cdaf384e1a67ull,
    0x3fef2f6d9406e7b5ull, 0x3c676b2c6c921968ull, 0x3fef3720dcef9069ull, 0xbc808a1883ccb5d2ull, 0x3fef3f0b555dc3faull,
    0xbc8fad5d3ffffa6full, 0x3fef472d4a07897cull, 0xbc900dae3875a949ull, 0x3fef4f87080d89f2ull, 0x3c74a385a63d07a7ull,
    0x3fef5818dcfba487ull, 0xbc82919e2040220full, 0x3fef60e316c98398ull, 0x3c8e5a50d5c192acull, 0x3fef69e603db3285ull,
    0x3c843a59ac016b4bull, 0x3fef7321f301b460ull, 0xbc82d52107b43e1full, 0x3fef7c97337b9b5full, 0xbc892ab93b470dc9ull,
    0x3fef864614f5a129ull, 0x3c74b604603a88d3ull, 0x3fef902ee78b3ff6ull, 0x3c83c5ec519d7271ull, 0x3fef9a51fbc74c83ull,
    0xbc8ff7128fd391f0ull, 0x3fefa4afa2a490daull, 0xbc8dae98e223747dull, 0x3fefaf482d8e67f1ull, 0x3c8ec3bc41aa2008ull,
    0x3fefba1bee615a27ull, 0x3c842b94c3a9eb32ull, 0x3fefc52b376bba97ull, 0x3c8a64a931d185eeull, 0x3fefd0765b6e4540ull,
    0xbc8e37bae43be3edull, 0x3fefdbfdad9cbe14ull, 0x3c77893b4d91cd9dull, 0x3fefe7c1819e90d8ull, 0x3c5305c14160cc89ull,
    0x3feff3c22b8f71f1ull,
};
// log: {invc, logc} of the 128 subintervals, as bits.
alignas(64) constexpr uint64_t kLogTable[256] = {
    0x3ff734f0c3e0de9full, 0xbfd7cc7f79e69000ull, 0x3ff713786a2ce91full, 0xbfd76feec20d0000ull, 0x3ff6f26008fab5a0ull,
    0xbfd713e31351e000ull, 0x3ff6d1a61f138c7dull, 0xbfd6b85b38287800ull, 0x3ff6b1490bc5b4d1ull, 0xbfd65d5590807800ull,
    0x3ff69147332f0cbaull, 0xbfd602d076180000ull, 0x3ff6719f18224223ull, 0xbfd5a8ca86909000ull, 0x3ff6524f99a51ed9ull,
    0xbfd54f4356035000ull, 0x3ff63356aa8f24c4ull, 0xbfd4f637c36b4000ull, 0x3ff614b36b9ddc14ull, 0xbfd49da7fda85000ull,
    0x3ff5f66452c65c4cull, 0xbfd445923989a800ull, 0x3ff5d867b5912c4full, 0xbfd3edf439b0b800ull, 0x3ff5babccb5b90deull,
    0xbfd396ce448f7000ull, 0x3ff59d61f2d91a78ull, 0xbfd3401e17bda000ull, 0x3ff5805612465687ull, 0xbfd2e9e2ef468000ull,
    0x3ff56397cee76bd3ull, 0xbfd2941b3830e000ull, 0x3ff54725e2a77f93ull, 0xbfd23ec58cda8800ull, 0x3ff52aff42064583ull,
    0xbfd1e9e129279000ull, 0x3ff50f22dbb2bddfull, 0xbfd1956d2b48f800ull, 0x3ff4f38f4734ded7ull, 0xbfd141679ab9f800ull,
    0x3ff4d843cfde2840ull, 0xbfd0edd094ef9800ull, 0x3ff4bd3ec078a3c8ull, 0xbfd09aa518db1000ull, 0x3ff4a27fc3e0258aull,
    0xbfd047e65263b800ull, 0x3ff4880524d48434ull, 0xbfcfeb224586f000ull, 0x3ff46dce1b192d0bull, 0xbfcf474a7517b000ull,
    0x3ff453d9d3391854ull, 0xbfcea4443d103000ull, 0x3ff43a2744b4845aull, 0xbfce020d44e9b000ull, 0x3ff420b54115f8fbull,
    0xbfcd60a22977f000ull, 0x3ff40782da3ef4b1ull, 0xbfccc00104959000ull, 0x3ff3ee8f5d57fe8full, 0xbfcc202956891000ull,
    0x3ff3d5d9a00b4ce9ull, 0xbfcb81178d811000ull, 0x3ff3bd60c010c12bull, 0xbfcae2c9ccd3d000ull, 0x3ff3a5242b75dab8ull,
    0xbfca45402e129000ull, 0x3ff38d22cd9fd002ull, 0xbfc9a877681df000ull, 0x3ff3755bc5847a1cull, 0xbfc90c6d69483000ull,
    0x3ff35dce49ad36e2ull, 0xbfc87120a645c000ull, 0x3ff34679984dd440ull, 0xbfc7d68fb4143000ull, 0x3ff32f5cceffcb24ull,
    0xbfc73cb83c627000ull, 0x3ff3187775a10d49ull, 0xbfc6a39a9b376000ull, 0x3ff301c8373e3990ull, 0xbfc60b3154b7a000ull,
    0x3ff2eb4ebb95f841ull, 0xbfc5737d76243000ull, 0x3ff2d50a0219a9d1ull, 0xbfc4dc7b8fc23000ull, 0x3ff2bef9a8b7fd2aull,
    0xbfc4462c51d20000ull, 0x3ff2a91c7a0c1babull, 0xbfc3b08abc830000ull, 0x3ff293726014b530ull, 0xbfc31b996b490000ull,
    0x3ff27dfa5757a1f5ull, 0xbfc2875490a44000ull, 0x3ff268b39b1d3bbfull, 0xbfc1f3b9f879a000ull, 0x3ff2539d838ff5bdull,
    0xbfc160c8252ca000ull, 0x3ff23eb7aac9083bull, 0xbfc0ce7f57f72000ull, 0x3ff22a012ba940b6ull, 0xbfc03cdc49fea000ull,
    0x3ff2157996cc4132ull, 0xbfbf57bdbc4b8000ull, 0x3ff201201dd2fc9bull, 0xbfbe370896404000ull, 0x3ff1ecf4494d480bull,
    0xbfbd17983ef94000ull, 0x3ff1d8f5528f6569ull, 0xbfbbf9674ed8a000ull, 0x3ff1c52311577e7cull, 0xbfbadc79202f6000ull,
    0x3ff1b17c74cb26e9ull, 0xbfb9c0c3e7288000ull, 0x3ff19e010c2c1ab6ull, 0xbfb8a646b372c000ull, 0x3ff18ab07bb670bdull,
    0xbfb78d01b3ac0000ull, 0x3ff1778a25efbcb6ull, 0xbfb674f145380000ull, 0x3ff1648d354c31daull, 0xbfb55e0e6d878000ull,
    0x3ff151b990275fddull, 0xbfb4485cdea1e000ull, 0x3ff13f0ea432d24cull, 0xbfb333d94d6aa000ull, 0x3ff12c8b7210f9daull,
    0xbfb22079f8c56000ull, 0x3ff11a3028ecb531ull, 0xbfb10e4698622000ull, 0x3ff107fbda8434afull, 0xbfaffa6c6ad20000ull,
    0x3ff0f5ee0f4e6bb3ull, 0xbfadda8d4a774000ull, 0x3ff0e4065d2a9fceull, 0xbfabbcece4850000ull, 0x3ff0d244632ca521ull,
    0xbfa9a1894012c000ull, 0x3ff0c0a77ce2981aull, 0xbfa788583302c000ull, 0x3ff0af2f83c636d1ull, 0xbfa5715e67d68000ull,
    0x3ff09ddb98a01339ull, 0xbfa35c8a49658000ull, 0x3ff08cabaf52e7dfull, 0xbfa149e364154000ull, 0x3ff07b9f2f4e28fbull,
    0xbf9e72c082eb8000ull, 0x3ff06ab58c358f19ull, 0xbf9a55f152528000ull, 0x3ff059eea5ecf92cull, 0xbf963d62cf818000ull,
    0x3ff04949cdd12c90ull, 0xbf9228fb8caa0000ull, 0x3ff038c6c6f0ada9ull, 0xbf8c317b20f90000ull, 0x3ff02865137932a9ull,
    0xbf8419355daa0000ull, 0x3ff0182427ea7348ull, 0xbf781203c2ec0000ull, 0x3ff008040614b195ull, 0xbf60040979240000ull,
    0x3fefe01ff726fa1aull, 0x3f6feff384900000ull, 0x3fefa11cc261ea74ull, 0x3f87dc41353d0000ull, 0x3fef6310b081992eull,
    0x3f93cea3c4c28000ull, 0x3fef25f63ceeadcdull, 0x3f9b9fc114890000ull, 0x3feee9c8039113e7ull, 0x3fa1b0d8ce110000ull,
    0x3feeae8078cbb1abull, 0x3fa58a5bd001c000ull, 0x3fee741aa29d0c9bull, 0x3fa95c8340d88000ull, 0x3fee3a91830a99b5ull,
    0x3fad276aef578000ull, 0x3fee01e009609a56ull, 0x3fb07598e598c000ull, 0x3fedca01e577bb98ull, 0x3fb253f5e30d2000ull,
    0x3fed92f20b7c9103ull, 0x3fb42edd8b380000ull, 0x3fed5cac66fb5cceull, 0x3fb606598757c000ull, 0x3fed272caa5ede9dull,
    0x3fb7da76356a0000ull, 0x3fecf26e3e6b2ccdull, 0x3fb9ab434e1c6000ull, 0x3fecbe6da2a77902ull, 0x3fbb78c7bb0d6000ull,
    0x3fec8b266d37086dull, 0x3fbd431332e72000ull, 0x3fec5894bd5d5804ull, 0x3fbf0a3171de6000ull, 0x3fec26b533bb9f8cull,
    0x3fc067152b914000ull, 0x3febf583eeece73full, 0x3fc147858292b000ull, 0x3febc4fd75db96c1ull, 0x3fc2266ecdca3000ull,
    0x3feb951e0c864a28ull, 0x3fc303d7a6c55000ull, 0x3feb65e2c5ef3e2cull, 0x3fc3dfc33c331000ull, 0x3feb374867c9888bull,
    0x3fc4ba366b7a8000ull, 0x3feb094b211d304aull, 0x3fc5933928d1f000ull, 0x3feadbe885f2ef7eull, 0x3fc66acd2418f000ull,
    0x3feaaf1d31603da2ull, 0x3fc740f8ec669000ull, 0x3fea82e63fd358a7ull, 0x3fc815c0f51af000ull, 0x3fea5740ef09738bull,
    0x3fc8e92954f68000ull, 0x3fea2c2a90ab4b27ull, 0x3fc9bb3602f84000ull, 0x3fea01a01393f2d1ull, 0x3fca8bed1c2c0000ull,
    0x3fe9d79f24db3c1bull, 0x3fcb5b515c01d000ull, 0x3fe9ae2505c7b190ull, 0x3fcc2967ccbcc000ull, 0x3fe9852ef297ce2full,
    0x3fccf635d5486000ull, 0x3fe95cbaeea44b75ull, 0x3fcdc1bd3446c000ull, 0x3fe934c69de74838ull, 0x3fce8c01b8cfe000ull,
    0x3fe90d4f2f6752e6ull, 0x3fcf5509c0179000ull, 0x3fe8e6528effd79dull, 0x3fd00e6c121fb800ull, 0x3fe8bfce9fcc007cull,
    0x3fd071b80e93d000ull, 0x3fe899c0dabec30eull, 0x3fd0d46b9e867000ull, 0x3fe87427aa2317fbull, 0x3fd13687334bd000ull,
    0x3fe84f00acb39a08ull, 0x3fd1980d67234800ull, 0x3fe82a49e8653e55ull, 0x3fd1f8ffe0cc8000ull, 0x3fe8060195f40260ull,
    0x3fd2595fd7636800ull, 0x3fe7e22563e0a329ull, 0x3fd2b9300914a800ull, 0x3fe7beb377dcb5adull, 0x3fd3187210436000ull,
    0x3fe79baa679725c2ull, 0x3fd377266dec1800ull, 0x3fe77907f2170657ull, 0x3fd3d54ffbaf3000ull, 0x3fe756cadbd6130cull,
    0x3fd432eee32fe000ull,
};
constexpr uint64_t kExpInvLn2N = 0x40671547652b82feull;
constexpr uint64_t kExpNegLn2HiN = 0xbf762e42fefa0000ull;
constexpr uint64_t kExpNegLn2LoN = 0xbd0cf79abc9e3b3aull;
constexpr uint64_t kExpC2 = 0x3fdffffffffffdbdull;
constexpr uint64_t kExpC3 = 0x3fc555555555543cull;
constexpr uint64_t kExpC4 = 0x3fa55555cf172b91ull;
constexpr uint64_t kExpC5 = 0x3f81111167a4d017ull;
constexpr uint64_t kExpShift = 0x4338000000000000ull;
constexpr uint64_t kLogLn2Hi = 0x3fe62e42fefa3800ull;
constexpr uint64_t kLogLn2Lo = 0x3d2ef35793c76730ull;
constexpr uint64_t kLogA0 = 0xbfe0000000000001ull;
constexpr uint64_t kLogA1 = 0x3fd555555551305bull;
constexpr uint64_t kLogA2 = 0xbfcfffffffeb4590ull;
constexpr uint64_t kLogA3 = 0x3fc999b324f10111ull;
constexpr uint64_t kLogA4 = 0xbfc55575e506c89full;
// log near 1: the polynomial B (B[0] = -1/2).
constexpr uint64_t kLogB0 = 0xbfe0000000000000ull;
constexpr uint64_t kLogB1 = 0x3fd5555555555577ull;
constexpr uint64_t kLogB2 = 0xbfcffffffffffdcbull;
constexpr uint64_t kLogB3 = 0x3fc999999995dd0cull;
constexpr uint64_t kLogB4 = 0xbfc55555556745a7ull;
constexpr uint64_t kLogB5 = 0x3fc24924a344de30ull;
constexpr uint64_t kLogB6 = 0xbfbfffffa4423d65ull;
constexpr uint64_t kLogB7 = 0x3fbc7184282ad6caull;
constexpr uint64_t kLogB8 = 0xbfb999eb43b068ffull;
constexpr uint64_t kLogB9 = 0x3fb78182f7afd085ull;
constexpr uint64_t kLogB10 = 0xbfb5521375d145cdull;
constexpr uint64_t kLog10Of2Lo = 0x3d59fef311f12b36ull;
constexpr uint64_t kInvLn10 = 0x3fdbcb7b1526e50eull;
constexpr uint64_t kLog10Of2Hi = 0x3fd34413509f6000ull;

__m512d constant(uint64_t bits) { return _mm512_castsi512_pd(_mm512_set1_epi64(static_cast<long long>(bits))); }

// exp of eight lanes; lanes with |x| < 2^-54 or |x| >= 512 (or not finite) are in `slow`.
__m512d exp8(__m512d x, __mmask8& slow) {
  const __m512i ix = _mm512_castpd_si512(x);
  // abstop = top 12 bits without the sign; fast iff abstop - 0x3c9 <= 0x3e (unsigned).
  const __m512i abstop = _mm512_and_si512(_mm512_srli_epi64(ix, 52), _mm512_set1_epi64(0x7ff));
  slow = _mm512_cmpgt_epu64_mask(_mm512_sub_epi64(abstop, _mm512_set1_epi64(0x3c9)), _mm512_set1_epi64(0x3e));
  const __m512d shift = constant(kExpShift);
  // kd = round(x * 128 / ln 2) via the shift; ki its integer bits.
  __m512d kd = _mm512_fmadd_pd(x, constant(kExpInvLn2N), shift);
  const __m512i ki = _mm512_castpd_si512(kd);
  kd = _mm512_sub_pd(kd, shift);
  // r = x - kd * ln 2 / 128 in two parts.
  __m512d r = _mm512_fmadd_pd(kd, constant(kExpNegLn2HiN), x);
  r = _mm512_fmadd_pd(kd, constant(kExpNegLn2LoN), r);
  // 2^(k/128) = scale * (1 + tail).
  const __m512i index = _mm512_slli_epi64(_mm512_and_si512(ki, _mm512_set1_epi64(127)), 1);
  const __m512i top = _mm512_slli_epi64(ki, 45);
  const __m512d tail = _mm512_castsi512_pd(_mm512_i64gather_epi64(index, kExpTable, 8));
  const __m512i sbits =
      _mm512_add_epi64(_mm512_i64gather_epi64(_mm512_add_epi64(index, _mm512_set1_epi64(1)), kExpTable, 8), top);
  const __m512d c23 = _mm512_fmadd_pd(r, constant(kExpC3), constant(kExpC2));
  const __m512d tail_r = _mm512_add_pd(r, tail);
  const __m512d r2 = _mm512_mul_pd(r, r);
  const __m512d c45 = _mm512_fmadd_pd(r, constant(kExpC5), constant(kExpC4));
  __m512d tmp = _mm512_fmadd_pd(c23, r2, tail_r);
  const __m512d r4 = _mm512_mul_pd(r2, r2);
  tmp = _mm512_fmadd_pd(r4, c45, tmp);
  const __m512d scale = _mm512_castsi512_pd(sbits);
  return _mm512_fmadd_pd(scale, tmp, scale);
}

// log of eight lanes of [0.5, 2) (log10's reduced argument) by glibc's two paths: the table
// path, and the polynomial path for values within [1 - 2^-4, 1 + 0x1.09p-4).
__m512d log_reduced8(__m512i ix) {
  const __mmask8 near_one = _mm512_cmplt_epu64_mask(_mm512_sub_epi64(ix, _mm512_set1_epi64(0x3fee000000000000ll)),
                                                    _mm512_set1_epi64(0x0003090000000000ll));
  const __m512d x = _mm512_castsi512_pd(ix);
  // Table path: x = 2^k z, log x = k ln 2 + log c + log1p(z / c - 1).
  const __m512i tmp = _mm512_sub_epi64(ix, _mm512_set1_epi64(0x3fe6000000000000ll));
  const __m512i i = _mm512_and_si512(_mm512_srli_epi64(tmp, 45), _mm512_set1_epi64(127));
  const __m512i k = _mm512_srai_epi64(tmp, 52);
  const __m512i iz =
      _mm512_sub_epi64(ix, _mm512_and_si512(tmp, _mm512_set1_epi64(static_cast<long long>(0xfff0000000000000ull))));
  const __m512i i2 = _mm512_slli_epi64(i, 1);
  const __m512d invc = _mm512_castsi512_pd(_mm512_i64gather_epi64(i2, kLogTable, 8));
  const __m512d logc =
      _mm512_castsi512_pd(_mm512_i64gather_epi64(_mm512_add_epi64(i2, _mm512_set1_epi64(1)), kLogTable, 8));
  const __m512d z = _mm512_castsi512_pd(iz);
  const __m512d r = _mm512_fmadd_pd(z, invc, _mm512_set1_pd(-1.0));
  const __m512d kd = _mm512_cvtepi32_pd(_mm512_cvtepi64_epi32(k));
  const __m512d w = _mm512_fmadd_pd(kd, constant(kLogLn2Hi), logc);
  const __m512d hi = _mm512_add_pd(r, w);
  __m512d lo = _mm512_add_pd(_mm512_sub_pd(w, hi), r);
  lo = _mm512_fmadd_pd(kd, constant(kLogLn2Lo), lo);
  const __m512d r2 = _mm512_mul_pd(r, r);
  const __m512d a12 = _mm512_fmadd_pd(r, constant(kLogA2), constant(kLogA1));
  const __m512d r3 = _mm512_mul_pd(r, r2);
  const __m512d a34 = _mm512_fmadd_pd(r, constant(kLogA4), constant(kLogA3));
  const __m512d lo_a0 = _mm512_fmadd_pd(r2, constant(kLogA0), lo);
  const __m512d poly = _mm512_fmadd_pd(a34, r2, a12);
  const __m512d table_path = _mm512_add_pd(_mm512_fmadd_pd(r3, poly, lo_a0), hi);
  if (near_one == 0) return table_path;
  // Near 1: log x = r - r^2 / 2 + r^3 B(r) with r = x - 1, the r^2 / 2 in two parts.
  const __m512d s = _mm512_sub_pd(x, _mm512_set1_pd(1.0));
  const __m512d s2 = _mm512_mul_pd(s, s);
  const __m512d s3 = _mm512_mul_pd(s, s2);
  const __m512d p1 = _mm512_fmadd_pd(s2, constant(kLogB3), _mm512_fmadd_pd(s, constant(kLogB2), constant(kLogB1)));
  const __m512d p2 = _mm512_fmadd_pd(s2, constant(kLogB6), _mm512_fmadd_pd(s, constant(kLogB5), constant(kLogB4)));
  const __m512d p3 =
      _mm512_fmadd_pd(s3, constant(kLogB10),
                      _mm512_fmadd_pd(s2, constant(kLogB9), _mm512_fmadd_pd(s, constant(kLogB8), constant(kLogB7))));
  const __m512d q = _mm512_fmadd_pd(_mm512_fmadd_pd(p3, s3, p2), s3, p1);
  const __m512d two27 = _mm512_set1_pd(0x1p27);
  const __m512d rhi = _mm512_fnmadd_pd(two27, s, _mm512_fmadd_pd(s, two27, s));
  const __m512d rlo = _mm512_sub_pd(s, rhi);
  const __m512d rhi2 = _mm512_mul_pd(rhi, rhi);
  const __m512d b0 = constant(kLogB0);
  const __m512d near_hi = _mm512_fmadd_pd(rhi2, b0, s);
  __m512d near_lo = _mm512_fmadd_pd(rhi2, b0, _mm512_sub_pd(s, near_hi));
  near_lo = _mm512_fmadd_pd(_mm512_mul_pd(b0, rlo), _mm512_add_pd(s, rhi), near_lo);
  const __m512d near_path = _mm512_add_pd(near_hi, _mm512_fmadd_pd(q, s3, near_lo));
  return _mm512_mask_blend_pd(near_one, table_path, near_path);
}

// log10 of eight lanes; lanes that are not positive normal finite values are in `slow`.
__m512d log10_8(__m512d x, __mmask8& slow) {
  const __m512i ix = _mm512_castpd_si512(x);
  // Positive normal finite: 2^-1022 <= x <= DBL_MAX (signed compare, so negatives are out).
  slow = _mm512_cmplt_epi64_mask(ix, _mm512_set1_epi64(0x0010000000000000ll)) |
         _mm512_cmpgt_epi64_mask(ix, _mm512_set1_epi64(0x7fefffffffffffffll));
  const __m512i k = _mm512_sub_epi64(_mm512_srli_epi64(ix, 52), _mm512_set1_epi64(1023));
  const __m512i negative = _mm512_srli_epi64(k, 63);  // 1 where k < 0
  const __m512d y = _mm512_cvtepi32_pd(_mm512_cvtepi64_epi32(_mm512_add_epi64(k, negative)));
  const __m512i reduced = _mm512_or_si512(_mm512_and_si512(ix, _mm512_set1_epi64(0x000fffffffffffffll)),
                                          _mm512_slli_epi64(_mm512_sub_epi64(_mm512_set1_epi64(0x3ff), negative), 52));
  const __m512d log_reduced = log_reduced8(reduced);
  // z = ivln10 * log(x') + y * log10_2lo, then z + y * log10_2hi, each product rounded.
  const __m512d z =
      _mm512_add_pd(_mm512_mul_pd(log_reduced, constant(kInvLn10)), _mm512_mul_pd(y, constant(kLog10Of2Lo)));
  return _mm512_add_pd(z, _mm512_mul_pd(y, constant(kLog10Of2Hi)));
}

// Applies `kernel` to x[0..n) eight at a time, the last vector masked; lanes it marks slow take
// `scalar`.
template <typename Kernel, typename Scalar>
void batch(const double* x, double* y, int n, Kernel kernel, Scalar scalar) {
  for (int i = 0; i < n; i += 8) {
    const int left = n - i;
    const __mmask8 in = left >= 8 ? static_cast<__mmask8>(0xff) : static_cast<__mmask8>((1u << left) - 1);
    const __m512d v = _mm512_mask_loadu_pd(_mm512_set1_pd(1.5), in, x + i);
    __mmask8 slow;
    const __m512d out = kernel(v, slow);
    slow &= in;
    alignas(64) double lanes[8];
    _mm512_store_pd(lanes, v);
    _mm512_mask_storeu_pd(y + i, in, out);
    while (slow != 0) {
      const int lane = __builtin_ctz(slow);
      y[i + lane] = scalar(lanes[lane]);
      slow &= static_cast<__mmask8>(slow - 1);
    }
  }
}

}  // namespace

void exp_batch(const double* x, double* y, int n) {
  batch(x, y, n, exp8, [](double v) { return std::exp(v); });
}

void log10_batch(const double* x, double* y, int n) {
  batch(x, y, n, log10_8, [](double v) { return std::log10(v); });
}

}  // namespace isac::sim::avx512
