/* STM32F407VG: 1 MiB of flash; the 128 KiB of SRAM1+SRAM2 (the 64 KiB of
   CCM RAM are not used). The firmware's budgets (README, issue 11). */
MEMORY
{
  FLASH : ORIGIN = 0x08000000, LENGTH = 1024K
  RAM   : ORIGIN = 0x20000000, LENGTH = 128K
}
